// Upload a mesh, fracture it (fragments printed as their frames arrive), fetch the result.
//
//   fracture_example BASE_URL API_KEY MESH_FILE [PATTERN]
//
// PATTERN is a pattern ID or built-in name (default: a new 24-cell uniform pattern).
#include <cstdio>
#include <exception>
#include <string>

#include "cleave/client.hpp"

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) {
    std::fprintf(stderr, "usage: fracture_example BASE_URL API_KEY MESH_FILE [PATTERN]\n");
    return 2;
  }
  try {
    cleave::Client cleave(argv[1], argv[2]);
    std::printf("service: %s\n", cleave.health().dump().c_str());

    cleave::UploadOptions upload;
    upload.progress = [](double fraction) { std::printf("  preparing %3.0f %%\n", fraction * 100); };
    cleave::json mesh = cleave.uploadMesh(argv[3], upload);
    std::string mesh_id = mesh.at("id").get<std::string>();
    std::printf("mesh %s: %d triangles\n", mesh_id.c_str(), mesh.at("triangles").get<int>());

    std::string pattern = argc == 5 ? argv[4]
                                    : cleave.createPattern("uniform", 24, 7).at("id").get<std::string>();
    cleave::FractureOptions options;
    options.seed = 3;
    auto summary = cleave.fracture(
        mesh_id, pattern, {0.1, 0.2, 0.3}, options, [](cleave::Fragment&& fragment) {
          auto cell = fragment.cell();
          std::printf("  fragment %s  cell %-4s  volume %.5f  %zu GLB bytes\n", fragment.id().c_str(),
                      cell ? std::to_string(*cell).c_str() : "-", fragment.volume(),
                      fragment.glb.size());
        });
    std::printf("result %s: %zu fragments\n", summary.result_id.c_str(), summary.fragments);
    std::printf("result GLB: %zu bytes\n", cleave.downloadResult(summary.result_id).size());
    return 0;
  } catch (const cleave::ApiError& err) {
    std::fprintf(stderr, "fracture_example: %d %s (%s): %s\n", err.status(), err.title().c_str(),
                 err.type().c_str(), err.detail().c_str());
  } catch (const std::exception& err) {
    std::fprintf(stderr, "fracture_example: %s\n", err.what());
  }
  return 1;
}
