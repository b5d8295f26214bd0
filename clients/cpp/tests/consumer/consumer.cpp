// Uses the installed package: the frame parser (header + library code) and a Client whose
// request fails to connect (libcurl linked through the package's dependencies).
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <cleave/client.hpp>
#include <cleave/frames.hpp>

namespace {

std::vector<std::uint8_t> frame(const char* kind, const std::string& meta) {
  std::vector<std::uint8_t> out(kind, kind + 4);
  const auto n = static_cast<std::uint32_t>(meta.size());
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<std::uint8_t>(n >> (8 * i)));
  for (int i = 0; i < 4; ++i) out.push_back(0);
  out.insert(out.end(), meta.begin(), meta.end());
  return out;
}

}  // namespace

int main() {
  cleave::FrameParser parser;
  const auto head = frame("HEAD", R"({"result": "res_x", "cells": 2})");
  parser.feed(head.data(), head.size());
  auto parsed = parser.next();
  if (!parsed || parsed->kind != cleave::FrameKind::Head || parsed->meta["cells"] != 2) {
    std::fprintf(stderr, "the parser did not decode the HEAD frame\n");
    return 1;
  }
  try {
    cleave::Client client("http://127.0.0.1:1");  // nothing listens on port 1
    client.health();
    std::fprintf(stderr, "health() on a closed port succeeded\n");
    return 1;
  } catch (const cleave::TransportError&) {
  }
  std::printf("cleave %s consumer ok\n", CLEAVE_PACKAGE_VERSION);
  return 0;
}
