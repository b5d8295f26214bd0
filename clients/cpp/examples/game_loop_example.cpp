// A fracture driven from a fixed-rate game loop: the request runs in the background (curl
// multi) and each tick takes the fragments that arrived, without ever blocking the loop.
//
//   game_loop_example BASE_URL API_KEY MESH_ID [PATTERN]
//
// (MESH_ID: a prepared mesh, e.g. `sample`, the server's seeded sample mesh.)
#include <chrono>
#include <cstdio>
#include <exception>
#include <string>
#include <thread>

#include "cleave/client.hpp"

int main(int argc, char** argv) {
  if (argc < 4 || argc > 5) {
    std::fprintf(stderr, "usage: game_loop_example BASE_URL API_KEY MESH_ID [PATTERN]\n");
    return 2;
  }
  try {
    cleave::Client cleave(argv[1], argv[2]);
    std::string pattern = argc == 5 ? argv[4] : "uniform-200";
    auto stream = cleave.openFracture(argv[3], pattern, {0.0, 0.0, 0.0});

    using clock = std::chrono::steady_clock;
    const auto tick = std::chrono::milliseconds(16);  // ~60 Hz
    int ticks = 0;
    std::size_t spawned = 0;
    auto next = clock::now();
    while (!stream.done()) {
      // ... simulate physics, run game logic ...
      for (auto& fragment : stream.poll()) {  // never blocks
        ++spawned;
        std::printf("tick %4d: spawn %s (%zu GLB bytes)\n", ticks, fragment.id().c_str(),
                    fragment.glb.size());
      }
      ++ticks;
      next += tick;
      std::this_thread::sleep_until(next);
    }
    std::printf("%zu fragments over %d ticks; result %s\n", spawned, ticks,
                stream.resultId().c_str());
    return 0;
  } catch (const std::exception& err) {
    std::fprintf(stderr, "game_loop_example: %s\n", err.what());
    return 1;
  }
}
