// Reproducibility (issue 16, item 4): two runs of one case on one machine give the same result,
// the mold triangulation included. The runs are separate processes of tests/tools/repro_probe.cpp
// (OpenMP at 2 threads, as on this project's machines): gmsh 4.8 used to mesh the molds in an
// OpenMP loop whose node numbering followed the threads' timing, so that the small tray's molds
// differed in every process (geometry/gmsh_util.hpp, GmshSession).
#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "tests/support/repro_dump.hpp"
#include "tests/support/run_case.hpp"

using namespace lamiflow;
namespace fs = std::filesystem;

namespace {

/// A fresh folder for one test's probe outputs, removed afterwards.
struct TempDir {
  explicit TempDir(const std::string& tag)
      : path(fs::temp_directory_path() / ("lamiflow_repro_" + tag + "_" + std::to_string(::getpid()))) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  fs::path path;
};

/// Runs the probe in its own process; returns its dump.
test::Dump probe(const std::string& mode, const fs::path& out) {
  const std::string cmd = "OMP_NUM_THREADS=2 '" + std::string(LAMIFLOW_REPRO_PROBE) + "' " + mode + " '" + out.string() + "'";
  const int rc = std::system(cmd.c_str());
  if (!(WIFEXITED(rc) && WEXITSTATUS(rc) == 0)) throw std::runtime_error(cmd + " failed (status " + std::to_string(rc) + ")");
  return test::read_dump(out.string());
}

/// Vertices of `a` and `b` (same count) that differ in any bit.
std::size_t differing_vertices(const test::Dump& a, const test::Dump& b, const std::string& key) {
  const auto va = test::get<std::array<double, 3>>(a, key), vb = test::get<std::array<double, 3>>(b, key);
  std::size_t n = 0;
  for (std::size_t i = 0; i < std::min(va.size(), vb.size()); ++i) n += std::memcmp(&va[i], &vb[i], sizeof va[i]) != 0;
  return n;
}

void expect_same_bits(const test::Dump& a, const test::Dump& b, const std::string& what) {
  ASSERT_EQ(a.size(), b.size()) << what;
  for (const auto& [key, bytes] : a) {
    ASSERT_TRUE(b.count(key)) << what << ": " << key;
    EXPECT_EQ(bytes.size(), b.at(key).size()) << what << ": " << key;
    if (bytes == b.at(key)) continue;
    ADD_FAILURE() << what << ": " << key << " differs"
                  << (key.find(".vertices") != std::string::npos
                          ? " (" + std::to_string(differing_vertices(a, b, key)) + " vertices)"
                          : std::string());
  }
}

/// Largest |a - b| over the array, relative to its largest |a|.
double relative_difference(const test::Dump& a, const test::Dump& b, const std::string& key) {
  const auto va = test::get<double>(a, key), vb = test::get<double>(b, key);
  EXPECT_EQ(va.size(), vb.size()) << key;
  double diff = 0.0, scale = 0.0;
  for (std::size_t i = 0; i < std::min(va.size(), vb.size()); ++i) {
    diff = std::max(diff, std::abs(va[i] - vb[i]));
    scale = std::max(scale, std::abs(va[i]));
  }
  return scale > 0.0 ? diff / scale : diff;
}

}  // namespace

TEST(Reproducible, SmallTrayMoldsAreTriangulatedBitForBitTheSameInSeparateProcesses) {
  // The molds of the small tray case (test::SMALL_TRAY: quarter model, about 5,000 triangles
  // each) as the model builder gives them, in two processes, and twice in this one. (This
  // executable's molds may differ from the probe's in the last bit of a few vertices: an
  // executable's copies of the Eigen functions that gmsh also uses are exported and replace
  // gmsh's own, and each executable has a different set of them.)
  TempDir dir("molds");
  const test::Dump a = probe("molds", dir.path / "a.bin"), b = probe("molds", dir.path / "b.bin");
  ASSERT_EQ(a.size(), 4u) << "lower and upper mold, vertices and triangles";
  using Triangle = std::array<std::int32_t, 3>;
  EXPECT_GT(test::get<Triangle>(a, "lower_mold.triangles").size(), 1000u);
  expect_same_bits(a, b, "two processes");
  auto sets = test::SMALL_TRAY;
  sets.push_back("output.frames=2");
  const test::Dump c = test::mold_dump(test::scene_model("battery_carrier.toml", sets));
  expect_same_bits(c, test::mold_dump(test::scene_model("battery_carrier.toml", sets)), "two models built in one process");
}

TEST(Reproducible, SmallTrayCaseGivesTheSameForceAndPositionsInSeparateProcesses) {
  // Two processes build and run the small tray case over its whole stroke (2.2 s, contact on
  // the molds, the scene's column remap of the LFT layers): the press force history and the
  // final node positions agree to 1e-9 relative. Measured: 0 (bit for bit). With the molds of the multi-threaded gmsh, 2 of 3 such pairs
  // differed by 0.9-1.7 % in press force and 0.2-8 mm in position (the difference of a few
  // triangles grows through the forming); pressed for 1 s only, by 2e-10 of the force.
  TempDir dir("case");
  const test::Dump a = probe("case", dir.path / "a.bin"), b = probe("case", dir.path / "b.bin");
  const auto force = test::get<double>(a, "press_force");
  ASSERT_GT(force.size(), 100u);
  ASSERT_GT(*std::max_element(force.begin(), force.end()), 0.0);
  for (const char* key : {"press_force", "x", "y", "z"}) {
    const double r = relative_difference(a, b, key);
    EXPECT_LE(r, 1e-9) << key;
    std::printf("%s: largest difference %.3g relative\n", key, r);
  }
}
