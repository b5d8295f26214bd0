// A minimal test harness: TEST(name) { CHECK(...); }, run by cleave_test::runAll().
#pragma once

#include <cstdio>
#include <exception>
#include <functional>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace cleave_test {

struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline std::vector<std::pair<std::string, std::function<void()>>>& registry() {
  static std::vector<std::pair<std::string, std::function<void()>>> tests;
  return tests;
}

struct Register {
  Register(const char* name, std::function<void()> fn) { registry().emplace_back(name, std::move(fn)); }
};

[[noreturn]] inline void fail(const char* file, int line, const std::string& what) {
  std::ostringstream out;
  out << file << ":" << line << ": " << what;
  throw Failure(out.str());
}

template <typename A, typename B>
void checkEq(const A& a, const B& b, const char* as, const char* bs, const char* file, int line) {
  if (!(a == b)) {
    std::ostringstream out;
    out << "CHECK_EQ(" << as << ", " << bs << "): " << a << " != " << b;
    fail(file, line, out.str());
  }
}

/// Run every test whose name contains `filter` (all when empty); 0 when all passed.
inline int runAll(const std::string& filter = "") {
  int passed = 0, failed = 0;
  for (auto& [name, fn] : registry()) {
    if (!filter.empty() && name.find(filter) == std::string::npos) continue;
    try {
      fn();
      ++passed;
      std::printf("ok    %s\n", name.c_str());
    } catch (const std::exception& err) {
      ++failed;
      std::printf("FAIL  %s\n      %s\n", name.c_str(), err.what());
    }
    std::fflush(stdout);
  }
  std::printf("%d passed, %d failed\n", passed, failed);
  return failed == 0 && passed > 0 ? 0 : 1;
}

}  // namespace cleave_test

#define CLEAVE_CAT2(a, b) a##b
#define CLEAVE_CAT(a, b) CLEAVE_CAT2(a, b)
#define TEST(name)                                                              \
  static void name();                                                           \
  static const ::cleave_test::Register CLEAVE_CAT(register_, name)(#name, name); \
  static void name()

#define CHECK(cond)                                                  \
  do {                                                               \
    if (!(cond)) ::cleave_test::fail(__FILE__, __LINE__, "CHECK(" #cond ")"); \
  } while (0)

#define CHECK_EQ(a, b) ::cleave_test::checkEq((a), (b), #a, #b, __FILE__, __LINE__)

// CHECK_THROWS(expr, Type) evaluates to nothing; the caught exception is discarded.
#define CHECK_THROWS(expr, Type)                                                          \
  do {                                                                                    \
    bool cleave_thrown = false;                                                           \
    try {                                                                                 \
      (void)(expr);                                                                       \
    } catch (const Type&) {                                                               \
      cleave_thrown = true;                                                               \
    }                                                                                     \
    if (!cleave_thrown) ::cleave_test::fail(__FILE__, __LINE__, #expr " did not throw " #Type); \
  } while (0)
