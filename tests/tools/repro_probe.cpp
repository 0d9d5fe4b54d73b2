// Test helper of tests/unit/test_reproducible.cpp, which runs it in separate processes:
//   lamiflow_repro_probe molds FILE   the small tray's molds as the model builder triangulates them
//   lamiflow_repro_probe case FILE    the small tray case, its whole 2.2 s stroke: press force
//                                     history and the final node positions
// Both write raw arrays (tests/support/repro_dump.hpp) for a bit-for-bit comparison.
#include <cstdio>
#include <exception>
#include <string>

#include "tests/support/repro_dump.hpp"
#include "tests/support/run_case.hpp"

using namespace lamiflow;

int main(int argc, char** argv) try {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s molds|case FILE\n", argv[0]);
    return 2;
  }
  const std::string mode = argv[1], path = argv[2];
  auto sets = test::SMALL_TRAY;
  sets.push_back("output.frames=2");
  sets.push_back("time.remap_interval=20");  // the scene's column remap of the LFT layers
  const ModelSpec model = test::scene_model("battery_carrier.toml", sets);
  test::Dump d;
  if (mode == "molds") {
    d = test::mold_dump(model);
  } else if (mode == "case") {
    const auto r = test::run_model(model);
    test::put(d, "press_force", r->sim->history().at("press_force"));
    const auto& f = r->rec.frames.back();
    test::put(d, "x", f.x);
    test::put(d, "y", f.y);
    test::put(d, "z", f.z);
  } else {
    std::fprintf(stderr, "unknown mode %s\n", mode.c_str());
    return 2;
  }
  test::write_dump(d, path);
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "repro_probe: %s\n", e.what());
  return 1;
}
