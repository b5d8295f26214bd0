// The client contract scenario (tests/contract/SCENARIO.md) run with the C++ client.
//
//   cleave_contract BASE_URL API_KEY SPOT_OBJ_PATH
//
// Prints one JSON document (keys sorted) on stdout; tests/contract/test_contract.py
// compares it with the Python and TypeScript clients' documents.
#include <cstdio>
#include <exception>
#include <functional>
#include <iostream>
#include <string>
#include <utility>
#include <vector>

#include "cleave/client.hpp"

namespace {

using cleave::json;

const cleave::Vec3 kImpact = {0.1, 0.2, 0.3};
const std::string kUnknownMesh = "mesh_" + std::string(32, '0');
const std::string kUnknownPattern = "pat_" + std::string(32, '0');

struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

json expectError(const std::string& which, const std::function<void()>& call) {
  try {
    call();
  } catch (const cleave::ApiError& err) {
    return {{"case", which}, {"status", err.status()}, {"type", err.type()}};
  }
  throw Failure(which + ": the request succeeded but should have failed");
}

json run(const std::string& base_url, const std::string& api_key, const std::string& spot) {
  cleave::Client cleave(base_url, api_key);
  cleave::Client anonymous(base_url);
  json doc = json::object();

  json mesh = cleave.uploadMesh(spot);
  doc["mesh"] = {{"id", mesh.at("id")}, {"triangles", mesh.at("triangles")}};
  const std::string mesh_id = mesh.at("id").get<std::string>();

  json pattern = cleave.createPattern("uniform", 24, 7);
  doc["pattern"] = {{"id", pattern.at("id")}, {"cells", pattern.at("cells")}};
  const std::string pattern_id = pattern.at("id").get<std::string>();

  cleave::FractureOptions seed3;
  seed3.seed = 3;
  std::vector<cleave::Fragment> frames;
  cleave::FractureSummary summary =
      cleave.fracture(mesh_id, pattern_id, kImpact, seed3,
                      [&](cleave::Fragment&& fragment) { frames.push_back(std::move(fragment)); });
  json fragments = json::array();
  for (const auto& f : frames) {
    fragments.push_back({{"id", f.meta.at("id")},
                         {"cell", f.meta.at("cell")},
                         {"triangles", f.meta.at("triangles")},
                         {"glb_bytes", f.glb.size()}});
  }
  doc["fracture"] = {{"result_id", summary.result_id},
                     {"head_cells", summary.header.at("cells")},
                     {"fragments", fragments},
                     {"tail_fragments", summary.trailer.at("fragments")}};

  json reads = json::array();
  for (const auto& f : frames) {
    json info = cleave.getFragment(f.id());
    cleave::Bytes data = cleave.downloadFragment(f.id());
    if (info.at("id") != f.meta.at("id") || data != f.glb) {
      throw Failure("fragment " + f.id() + ": stored bytes differ from the stream");
    }
    reads.push_back({{"id", f.id()}, {"glb_bytes", data.size()}});
  }
  doc["fragment_reads"] = reads;
  doc["result_glb_bytes"] = cleave.downloadResult(summary.result_id).size();

  cleave::VariantOptions variants;
  variants.seed = 0;
  json variant_set = cleave.buildVariants(mesh_id, "uniform-200", 4, variants);
  json swap = cleave.swap(mesh_id, {0.0, 0.5, 0.0});
  const std::string variant_id = swap.at("variant_id").get<std::string>();
  doc["swap"] = {{"set_id", variant_set.at("id")},
                 {"variant_id", variant_id},
                 {"variant_bytes", cleave.downloadVariant(variant_id).size()}};

  auto ignore = [](cleave::Fragment&&) {};
  doc["errors"] = json::array({
      expectError("unknown_mesh", [&] { cleave.getMesh(kUnknownMesh); }),
      expectError("bad_pattern", [&] { cleave.createPattern("uniform", 0); }),
      expectError("no_api_key",
                  [&] { anonymous.fracture(mesh_id, pattern_id, kImpact, seed3, ignore); }),
      expectError("unknown_pattern",
                  [&] { cleave.fracture(mesh_id, kUnknownPattern, kImpact, seed3, ignore); }),
      expectError("bad_stream_ref", [&] { cleave.getFragment("not-an-id"); }),
  });
  return doc;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: cleave_contract BASE_URL API_KEY SPOT_OBJ_PATH\n");
    return 2;
  }
  try {
    std::cout << run(argv[1], argv[2], argv[3]).dump(1) << "\n";
    return 0;
  } catch (const std::exception& err) {
    std::fprintf(stderr, "cleave_contract: %s\n", err.what());
    return 1;
  }
}
