// The client against a real server (tests/server.sh starts it; ctest passes its URL).
//
//   client_test BASE_URL API_KEY MESH_DIR [FILTER]
//
// MESH_DIR holds the shared test meshes (spot.obj); the environment variable
// CLEAVE_MESHES overrides it. Exit 77 (skipped) when spot.obj is absent.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "cleave/client.hpp"
#include "check.hpp"

using cleave::ApiError;
using cleave::Bytes;
using cleave::Client;
using cleave::Fragment;
using cleave::json;

namespace {

std::string g_url, g_key, g_spot;

const cleave::Vec3 kImpact = {0.1, 0.2, 0.3};

bool isGlb(const Bytes& data) {
  return data.size() >= 12 && data[0] == 'g' && data[1] == 'l' && data[2] == 'T' && data[3] == 'F';
}

// The mesh and pattern every fracture test uses (uploaded once).
struct Shared {
  std::string mesh_id, pattern_id;
};

const Shared& shared() {
  static Shared s = [] {
    Client cleave(g_url, g_key);
    Shared out;
    out.mesh_id = cleave.uploadMesh(g_spot).at("id").get<std::string>();
    out.pattern_id = cleave.createPattern("uniform", 24, 7).at("id").get<std::string>();
    return out;
  }();
  return s;
}

cleave::FractureOptions seeded(int seed) {
  cleave::FractureOptions o;
  o.seed = seed;
  return o;
}

template <typename F>
ApiError expectApiError(F&& call) {
  try {
    call();
  } catch (const ApiError& err) {
    return err;
  }
  throw cleave_test::Failure("expected an ApiError");
}

}  // namespace

TEST(health_and_ready) {
  Client cleave(g_url, g_key);
  CHECK(cleave.health().is_object());
  CHECK_EQ(cleave.ready().at("status").get<std::string>(), "ready");
  CHECK_EQ(cleave.baseUrl(), g_url);
  Client slash(g_url + "/", g_key);
  CHECK(slash.health().is_object());
}

TEST(patterns) {
  Client cleave(g_url, g_key);
  json pattern = cleave.createPattern("clustered", 30, 5, "cube", json{{"bias", 1.5}});
  std::string id = pattern.at("id").get<std::string>();
  CHECK_EQ(pattern.at("cells").get<int>(), 30);
  CHECK_EQ(cleave.createPattern("clustered", 30, 5, "cube", json{{"bias", 1.5}}).at("id"), id);
  CHECK_EQ(cleave.getPattern(id).at("id"), id);
  bool listed = false;
  for (const auto& p : cleave.listPatterns()) listed = listed || p.at("id") == id;
  CHECK(listed);
  Bytes file = cleave.downloadPattern(id);
  CHECK(!file.empty());
  CHECK_EQ(cleave.uploadPattern(file).at("id"), id);  // same content, same ID
  json cells = cleave.patternCells(id);
  CHECK(cells.is_object());
}

TEST(upload_reports_progress_and_prepares) {
  Client cleave(g_url, g_key);
  std::vector<double> seen;
  cleave::UploadOptions options;
  options.progress = [&](double f) { seen.push_back(f); };
  options.name = "spot-cpp";
  json mesh = cleave.uploadMesh(g_spot, options);
  CHECK(mesh.at("id").get<std::string>().rfind("mesh_", 0) == 0);
  CHECK_EQ(mesh.at("triangles").get<int>(), 5856);
  CHECK(!seen.empty());
  CHECK_EQ(seen.back(), 1.0);
  CHECK_EQ(cleave.getMesh(mesh.at("id")).at("id"), mesh.at("id"));
  bool listed = false;
  for (const auto& m : cleave.listMeshes()) listed = listed || m.at("id") == mesh.at("id");
  CHECK(listed);
  CHECK(!cleave.downloadMesh(mesh.at("id")).empty());
  // The same bytes uploaded from memory prepare to the same mesh.
  cleave::UploadOptions from_memory;
  from_memory.format = "obj";
  CHECK_EQ(cleave.uploadMesh(cleave::readFile(g_spot), from_memory).at("id"), mesh.at("id"));
}

TEST(blocking_fracture_streams_every_fragment) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  std::vector<Fragment> fragments;
  auto summary = cleave.fracture(s.mesh_id, s.pattern_id, kImpact, seeded(3),
                                 [&](Fragment&& f) { fragments.push_back(std::move(f)); });
  CHECK_EQ(summary.header.at("cells").get<int>(), 24);
  CHECK(summary.result_id.rfind("res_", 0) == 0);
  CHECK_EQ(summary.fragments, fragments.size());
  CHECK_EQ(summary.trailer.at("fragments").get<std::size_t>(), fragments.size());
  CHECK_EQ(summary.trailer.at("status").get<std::string>(), "ok");
  CHECK(fragments.size() > 1);
  std::set<std::string> ids;
  for (const auto& f : fragments) {
    CHECK(isGlb(f.glb));
    CHECK(f.volume() > 0);
    ids.insert(f.id());
    // Metadata first, as the contract scenario does: GET /v1/fragments/{id} waits for the
    // result's background store write, GET .../glb (at the time of writing) does not.
    CHECK_EQ(cleave.getFragment(f.id()).at("id").get<std::string>(), f.id());
    CHECK(cleave.downloadFragment(f.id()) == f.glb);
  }
  CHECK_EQ(ids.size(), fragments.size());
  CHECK(isGlb(cleave.downloadResult(summary.result_id)));
  CHECK_EQ(cleave.getResult(summary.result_id).at("id").get<std::string>(), summary.result_id);
}

TEST(polled_stream_gives_the_same_fragments) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  std::vector<std::string> blocking;
  cleave.fracture(s.mesh_id, s.pattern_id, kImpact, seeded(11),
                  [&](Fragment&& f) { blocking.push_back(f.id()); });

  auto stream = cleave.openFracture(s.mesh_id, s.pattern_id, kImpact, seeded(11));
  std::vector<std::string> polled;
  int polls = 0;
  auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (!stream.done()) {
    auto t0 = std::chrono::steady_clock::now();
    for (auto& f : stream.poll()) {
      CHECK(isGlb(f.glb));
      polled.push_back(f.id());
    }
    // poll() never waits for the network (generous bound for a loaded machine).
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(2));
    ++polls;
    CHECK(std::chrono::steady_clock::now() < deadline);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  CHECK(polls >= 1);  // a cached result may arrive whole before the first poll
  CHECK(stream.hasHeader());
  CHECK(polled == blocking);
  CHECK_EQ(stream.trailer().at("fragments").get<std::size_t>(), polled.size());
  CHECK(stream.resultId().rfind("res_", 0) == 0);
  CHECK(stream.bytesReceived() > 0);
  CHECK(stream.poll().empty());  // done: nothing more, no error
  CHECK(stream.finished());
  CHECK(!stream.failed());
}

TEST(wait_drives_a_stream_without_busy_polling) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  auto stream = cleave.openFracture(s.mesh_id, "uniform-200", {0.0, 0.3, 0.0}, seeded(1));
  std::size_t n = 0;
  while (!stream.done()) n += stream.wait(100).size();
  CHECK_EQ(stream.trailer().at("fragments").get<std::size_t>(), n);
}

TEST(refracture_a_fragment) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  std::vector<Fragment> first;
  cleave.fracture(s.mesh_id, s.pattern_id, kImpact, seeded(3),
                  [&](Fragment&& f) { first.push_back(std::move(f)); });
  std::string parent = first.front().id();
  std::vector<Fragment> pieces;
  auto summary = cleave.fractureFragment(parent, "uniform-200", {0.0, 0.0, 0.0}, seeded(0),
                                         [&](Fragment&& f) { pieces.push_back(std::move(f)); });
  CHECK(!pieces.empty());
  CHECK_EQ(summary.fragments, pieces.size());
  auto stream = cleave.openFragmentFracture(parent, "uniform-200", {0.0, 0.0, 0.0}, seeded(0));
  std::size_t n = 0;
  while (!stream.done()) n += stream.wait(100).size();
  CHECK_EQ(n, pieces.size());
}

TEST(fracture_as_one_glb) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  cleave::FractureOptions o = seeded(5);
  o.direction = cleave::Vec3{0.0, 0.0, 1.0};
  CHECK(isGlb(cleave.fractureGlb(s.mesh_id, s.pattern_id, kImpact, o)));
  std::size_t n = 0;
  auto summary = cleave.fracture(s.mesh_id, "uniform-200", kImpact, [&](Fragment&&) { ++n; });
  CHECK_EQ(summary.fragments, n);
}

TEST(variants_and_swap) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  std::vector<double> seen;
  cleave::VariantOptions o;
  o.progress = [&](double f) { seen.push_back(f); };
  json set = cleave.buildVariants(s.mesh_id, "uniform-200", 4, o);
  CHECK(set.at("id").get<std::string>().rfind("vset_", 0) == 0);
  CHECK(!seen.empty());
  json swap = cleave.swap(s.mesh_id, {0.0, 0.5, 0.0});
  CHECK(swap.contains("variant_id"));
  cleave::SwapOptions named;
  named.set_id = set.at("id").get<std::string>();
  CHECK_EQ(cleave.swap(s.mesh_id, {0.0, 0.5, 0.0}, named).at("variant_id"), swap.at("variant_id"));
  CHECK(isGlb(cleave.downloadVariant(swap.at("variant_id").get<std::string>())));
  CHECK_EQ(cleave.listVariants(s.mesh_id).at("current"), set.at("id"));
}

TEST(errors_carry_problem_details) {
  Client cleave(g_url, g_key);
  Client anonymous(g_url);
  const Shared& s = shared();
  auto ignore = [](Fragment&&) {};

  ApiError unknown = expectApiError([&] { cleave.getMesh("mesh_" + std::string(32, '0')); });
  CHECK_EQ(unknown.status(), 404);
  CHECK_EQ(unknown.type(), "urn:cleave:problem:not-found");
  CHECK_EQ(unknown.slug(), "not-found");
  CHECK(unknown.problem().is_object());
  CHECK(!unknown.title().empty());

  ApiError bad = expectApiError([&] { cleave.createPattern("uniform", 0); });
  CHECK_EQ(bad.status(), 422);

  ApiError key = expectApiError(
      [&] { anonymous.fracture(s.mesh_id, s.pattern_id, kImpact, seeded(3), ignore); });
  CHECK_EQ(key.status(), 401);
  CHECK(key.type().rfind("urn:cleave:problem:", 0) == 0);

  ApiError pattern = expectApiError([&] {
    cleave.fracture(s.mesh_id, "pat_" + std::string(32, '0'), kImpact, seeded(3), ignore);
  });
  CHECK_EQ(pattern.status(), 404);

  ApiError ref = expectApiError([&] { cleave.getFragment("not-an-id"); });
  CHECK_EQ(ref.status(), 422);
  CHECK_EQ(ref.type(), "urn:cleave:problem:validation-error");

  // A refused stream fails from poll(), with the same problem.
  auto stream = anonymous.openFracture(s.mesh_id, s.pattern_id, kImpact, seeded(3));
  ApiError polled = expectApiError([&] {
    while (!stream.done()) stream.wait(100);
  });
  CHECK_EQ(polled.status(), 401);
  CHECK(!stream.done());
  CHECK(stream.failed());
  CHECK(stream.finished());
  CHECK_EQ(expectApiError([&] { stream.poll(); }).status(), 401);  // sticky

  // The client stays usable after errors.
  CHECK(cleave.health().is_object());
}

TEST(callback_exceptions_abort_the_stream_and_propagate) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  struct Stop {};
  int seen = 0;
  bool caught = false;
  try {
    cleave.fracture(s.mesh_id, s.pattern_id, kImpact, seeded(3), [&](Fragment&&) {
      ++seen;
      throw Stop{};
    });
  } catch (const Stop&) {
    caught = true;
  }
  CHECK(caught);
  CHECK_EQ(seen, 1);
  CHECK(cleave.health().is_object());
}

TEST(cancel_a_stream) {
  Client cleave(g_url, g_key);
  const Shared& s = shared();
  auto stream = cleave.openFracture(s.mesh_id, "uniform-200", {0.2, 0.0, 0.0}, seeded(9));
  stream.poll();
  stream.cancel();
  CHECK(!stream.done());
  CHECK(stream.finished());
  CHECK(!stream.failed());
  CHECK(stream.poll().empty());
  // Moving a stream keeps it working; destroying one mid-transfer is fine.
  auto other = cleave.openFracture(s.mesh_id, "uniform-200", {0.2, 0.0, 0.0}, seeded(9));
  auto moved = std::move(other);
  moved.poll();
}

TEST(connection_refused_is_a_transport_error) {
  Client nowhere("http://127.0.0.1:9", "", cleave::ClientOptions{5.0, 2.0});
  CHECK_THROWS(nowhere.health(), cleave::TransportError);
  auto stream = nowhere.openFracture("mesh_x", "uniform-200", kImpact);
  bool thrown = false;
  try {
    for (int i = 0; i < 100 && !stream.finished(); ++i) stream.wait(50);
  } catch (const cleave::TransportError&) {
    thrown = true;
  }
  CHECK(thrown);
}

int main(int argc, char** argv) {
  if (argc < 4) {
    std::fprintf(stderr, "usage: client_test BASE_URL API_KEY MESH_DIR [FILTER]\n");
    return 2;
  }
  g_url = argv[1];
  g_key = argv[2];
  const char* env = std::getenv("CLEAVE_MESHES");
  std::string dir = env != nullptr && *env != '\0' ? env : argv[3];
  g_spot = dir + "/spot.obj";
  if (!std::ifstream(g_spot)) {
    std::printf("skipped: %s not found (set CLEAVE_MESHES)\n", g_spot.c_str());
    return 77;
  }
  return cleave_test::runAll(argc > 4 ? argv[4] : "");
}
