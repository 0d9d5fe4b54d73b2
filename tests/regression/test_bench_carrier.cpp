/// `lamiflow bench carrier` (optimize/bench/carrier_bench.cpp): the comparison at common material points
/// and the command's quick option set. The full benchmark's table is in core/README.md
/// ("Run time against error").
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>
#include <string>
#include <vector>

#include "optimize/bench/carrier_bench.hpp"
#include "app/case_file.hpp"
#include "geometry/model_builder.hpp"
#include "core/simulation.hpp"
#include "tests/support/cli.hpp"

namespace lamiflow::test {
namespace {

/// Round-off of the trilinear inverse map and interpolation (Newton to 1e-12 in natural
/// coordinates, coordinates of a few 100 mm): 1e-9 mm.
constexpr double TOL_POSITION = 1e-9;

std::string scene() { return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/scenes/battery_carrier.toml"; }

/// The reduced carrier's initial state as if it were a finished run: positions = the
/// initial ones, A = A0 + a layer-dependent constant, a force history linear in the gap.
optimize::CarrierRun unrun(const ModelSpec& spec, const optimize::CarrierControls& c, double force_scale) {
  optimize::CarrierRun r;
  r.controls = c;
  r.ok = true;
  r.mesh = spec.mesh;
  r.n_elements = spec.mesh.n_elements();
  r.x = spec.mesh.x;
  r.y = spec.mesh.y;
  r.z = spec.mesh.z;
  r.A.resize(r.n_elements);
  r.lft.resize(r.n_elements);
  for (std::size_t e = 0; e < r.n_elements; ++e) {
    r.lft[e] = std::holds_alternative<SuspensionParams>(spec.materials[spec.element_material[e]].law);
    const double d = 0.1 * spec.mesh.layer[e];
    r.A[e] = {0.5 - d, 0.5, d, 0.0, 0.0, 0.0};
  }
  for (int i = 0; i <= 100; ++i) {
    r.gap.push_back(41.0 - 0.38 * i);
    r.force.push_back(force_scale * 1000.0 * i);
  }
  return r;
}

optimize::CarrierRun unrun(const optimize::CarrierControls& c, double force_scale) {
  return unrun(geometry::make_model(app::read_case(scene(), optimize::reduced_carrier_sets(c))), c, force_scale);
}

TEST(BenchCarrier, SameStateOnAnotherMeshComparesToZero) {
  // Material points of the 10 mm, 2-per-layer charge located in the 30 mm, 1-per-layer one:
  // the identity map is trilinear, so the interpolated initial positions are exact, and A
  // constant per layer is the same at every point of the layer.
  const optimize::CarrierRun fine = unrun({2.5e-5, 10.0, 2, 1, "quadratic", ""}, 1.0);
  const optimize::CarrierRun coarse = unrun({2.5e-5, 30.0, 1, 1, "quadratic", ""}, 1.0);
  ASSERT_GT(fine.n_elements, 4 * coarse.n_elements);
  const optimize::CarrierErrors e = optimize::compare_carrier_runs(fine, coarse);
  EXPECT_EQ(e.x_points, fine.mesh.n_nodes());  // every node found
  EXPECT_GT(e.a_points, 0u);
  EXPECT_LE(e.x_max, TOL_POSITION);
  EXPECT_EQ(e.a_max, 0.0);
  EXPECT_EQ(e.f_l2, 0.0);
  // A shifted node, another A in one element and 2 % more force are seen as such.
  optimize::CarrierRun moved = coarse;
  for (double& z : moved.z) z += 0.5;
  for (std::size_t el = 0; el < moved.n_elements; ++el)
    if (moved.lft[el]) {
      moved.A[el][0] -= 0.2;
      moved.A[el][1] += 0.2;
      break;
    }
  for (double& f : moved.force) f *= 1.02;
  const optimize::CarrierErrors m = optimize::compare_carrier_runs(fine, moved);
  EXPECT_NEAR(m.x_max, 0.5, TOL_POSITION);
  EXPECT_NEAR(m.x_rms, 0.5, TOL_POSITION);
  EXPECT_NEAR(m.a_max, 0.2 * std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(m.f_max, 0.02, 1e-12);
  EXPECT_NEAR(m.f_l2, 0.02, 1e-12);
}

TEST(BenchCarrier, QuickOptionSetPrintsTheTable) {
  // About 15 s: a 105-element reference and one variant per control.
  const Cmd c = run_cli("bench carrier --quick --threads 1 --scene " + scene());
  ASSERT_EQ(c.rc, 0) << c.out;
  std::istringstream in(c.out);
  std::string line;
  std::vector<std::string> rows;
  while (std::getline(in, line))
    if (line.rfind("| ", 0) == 0 && line.rfind("| control", 0) != 0) rows.push_back(line);
  ASSERT_EQ(rows.size(), 5u) << c.out;
  EXPECT_NE(rows[0].find("| reference |"), std::string::npos);
  EXPECT_NE(rows[0].find("| 0 | 0 | 0 | 0 | 0 | 0 | 0 |"), std::string::npos) << rows[0];
  for (const char* g : {"time.target_dt", "in-plane mesh", "time.orientation_interval", "closure (model)"}) {
    bool found = false;
    for (const auto& r : rows) found |= r.find(std::string("| ") + g + " |") != std::string::npos;
    EXPECT_TRUE(found) << g;
  }
  EXPECT_EQ(c.out.find("nan"), std::string::npos) << c.out;
  // The orientation interval k = 10 at dt = 2e-4 s: h = 2e-3 s at strain rates up to
  // v / h = 20 / 4 = 5/s, so the first-order bound of the verification test
  // (test_orientation_interval.cpp, C_EULER = 0.5 per unit strain rate) gives
  // 0.5 x 2e-3 x 5 = 5e-3 per element; 2e-2 leaves 4x for the flow's response to A (measured:
  // RMS 2.4e-3, max 7.3e-3).
  for (const auto& r : rows) {
    if (r.find("| time.orientation_interval |") == std::string::npos) continue;
    std::vector<std::string> cells;
    std::stringstream ss(r);
    std::string cell;
    while (std::getline(ss, cell, '|')) cells.push_back(cell);
    ASSERT_GE(cells.size(), 15u) << r;
    const double a_rms = std::stod(cells[11]), a_max = std::stod(cells[12]);
    EXPECT_GT(a_rms, 0.0) << r;
    EXPECT_LE(a_max, 2e-2) << r;
  }
}

TEST(BenchConvergence, QuickLevelsPrintTheTableAndTheJsonLine) {
  // About 6 s: two controls at three coarse levels each (the machinery, not the figures).
  const Cmd c = run_cli("bench convergence --quick --threads 1 --scene " + scene());
  ASSERT_EQ(c.rc, 0) << c.out;
  std::istringstream in(c.out);
  std::string line, json;
  std::vector<std::string> rows;
  while (std::getline(in, line)) {
    if (line.rfind("| in-plane mesh", 0) == 0 || line.rfind("| time.target_dt", 0) == 0) rows.push_back(line);
    if (line.rfind("json: ", 0) == 0) json = line;
  }
  ASSERT_EQ(rows.size(), 6u) << c.out;  // per control: two steps and the observed order
  EXPECT_NE(rows[2].find("observed order (r = 2)"), std::string::npos) << rows[2];
  ASSERT_FALSE(json.empty()) << c.out;
  for (const char* key : {"\"in-plane mesh\"", "\"time.target_dt\"", "\"d12\"", "\"d23\"", "\"order_max_force\""})
    EXPECT_NE(json.find(key), std::string::npos) << key;
  // Different levels give different results: no difference is exactly zero.
  EXPECT_EQ(json.find("\"shape_rms\": 0,"), std::string::npos) << json;
  EXPECT_EQ(c.out.find("nan"), std::string::npos) << c.out;
  // The base (40 mm, 4e-4 s) is a level of both controls: it runs once, its second use is the
  // first run's (the solver is reproducible bit for bit, core/README.md), so 5 runs, not 6.
  const std::string reused = "(the run of these controls above)";
  const auto first = c.out.find(reused);
  EXPECT_NE(first, std::string::npos) << c.out;
  EXPECT_EQ(c.out.find(reused, first + 1), std::string::npos) << c.out;
}

TEST(BenchConvergence, BadInputStopsBeforeAnyRun) {
  // A scene that is not there, or a --set key it does not have, is bad input (exit 2) named
  // once before the first run, not a table of nine failed rows after minutes of the others.
  const Cmd missing = run_cli("bench convergence --quick --threads 1 --scene no_such_scene.toml");
  EXPECT_EQ(missing.rc, 2) << missing.out;
  EXPECT_NE(missing.out.find("no_such_scene.toml"), std::string::npos) << missing.out;
  EXPECT_EQ(missing.out.find("| in-plane mesh"), std::string::npos) << missing.out;
  EXPECT_EQ(missing.out.find("level 1/3"), std::string::npos) << missing.out;
  const Cmd key = run_cli("bench carrier --quick --threads 1 --scene " + scene() + " --set time.no_such_key=1");
  EXPECT_EQ(key.rc, 2) << key.out;
  EXPECT_NE(key.out.find("no_such_key"), std::string::npos) << key.out;
  EXPECT_EQ(key.out.find("run 1/"), std::string::npos) << key.out;
}

TEST(BenchConvergence, ObservedOrderOfThreeLevelsWithOneOrTwoRatios) {
  // Differences of an error C h^p between successive levels, for the order p back: one ratio
  // (10, 5, 2.5 mm) and the two of 1, 2, 3 elements through a layer (h = 1, 1/2, 1/3: ratios 2
  // and 1.5, where ln(d12/d23) / ln r has no single r). The bisection ends at 1e-13 in p; 1e-9
  // is far above that and below anything a table prints (4 digits).
  constexpr double TOL_ORDER = 1e-9;
  for (const double p : {2.0, 1.0, 0.5, 0.05, -0.7}) {
    const auto d = [&](double h1, double h2) { return std::abs(3.0 * (std::pow(h1, p) - std::pow(h2, p))); };
    EXPECT_NEAR(optimize::observed_order(10.0, 5.0, 2.5, d(10.0, 5.0), d(5.0, 2.5)), p, TOL_ORDER) << p;
    EXPECT_NEAR(optimize::observed_order(1.0, 0.5, 1.0 / 3.0, d(1.0, 0.5), d(0.5, 1.0 / 3.0)), p, TOL_ORDER) << p;
  }
  // With one ratio the closed form itself: ln(0.3 / 0.1) / ln 2.
  EXPECT_DOUBLE_EQ(optimize::observed_order(4.0, 2.0, 1.0, 0.3, 0.1), std::log(3.0) / std::log(2.0));
  // No order: levels that do not refine, a zero difference.
  EXPECT_TRUE(std::isnan(optimize::observed_order(5.4, 5.4, 5.4, 0.1, 0.1)));
  EXPECT_TRUE(std::isnan(optimize::observed_order(1.0, 0.5, 1.0 / 3.0, 0.0, 0.1)));
}

TEST(BenchConvergence, QuarterCarrierIsTheSceneWithQuarterSymmetry) {
  // `bench convergence --carrier quarter` forms the scene as shipped: its base level builds the
  // model that `lamiflow run` builds with only mesh.charge.symmetry="quarter" (the same mesh,
  // step target, remap interval), and its layer levels put d elements through each LFT layer and
  // 2d through the woven layer, so the count of elements grows as d (about 17 s, mostly gmsh).
  const optimize::ConvergenceOptions q = optimize::quarter_convergence_defaults();
  EXPECT_EQ(q.model, optimize::CarrierModel::quarter);
  ASSERT_EQ(q.mesh_size.size(), 3u);
  EXPECT_NEAR(q.mesh_size[0] / q.mesh_size[1], q.mesh_size[1] / q.mesh_size[2], 1e-12);  // one ratio: an observed order
  EXPECT_EQ(q.mesh_size[2], q.base.mesh_size);
  const ModelSpec scene_model = geometry::make_model(app::read_case(scene(), {"mesh.charge.symmetry=\"quarter\""}));
  const ModelSpec base = geometry::make_model(app::read_case(scene(), optimize::quarter_carrier_sets(q.base)));
  EXPECT_EQ(base.mesh.n_elements(), scene_model.mesh.n_elements());
  EXPECT_EQ(base.mesh.x, scene_model.mesh.x);
  EXPECT_EQ(base.time.target_dt, scene_model.time.target_dt);
  EXPECT_EQ(base.time.remap_interval, scene_model.time.remap_interval);
  EXPECT_GT(base.time.remap_interval, 0);  // the scene remaps its LFT layers; the reduced carrier does not
  optimize::CarrierControls c3 = q.base;
  c3.layer_divisions = 3;
  const ModelSpec three = geometry::make_model(app::read_case(scene(), optimize::quarter_carrier_sets(c3)));
  EXPECT_EQ(three.mesh.n_elements(), 3 * base.mesh.n_elements());
  // The comparison of two of its runs: here the base's initial state against itself, every
  // material point found and nothing apart. Before, every element's search box reached back to
  // the mesh's minimum (up to all 49,744 elements in a cell: two comparisons had not finished
  // after 14 min), and a Newton solve that had not converged could end inside [-1, 1]^3 and be
  // taken as the point's element: this comparison then put a node 8.9 mm from itself.
  const optimize::CarrierRun r = unrun(base, q.base, 1.0);
  const auto t0 = std::chrono::steady_clock::now();
  const optimize::CarrierErrors e = optimize::compare_carrier_runs(r, r);
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(e.x_points, base.mesh.n_nodes());
  EXPECT_LE(e.x_max, TOL_POSITION);
  EXPECT_EQ(e.a_max, 0.0);
  std::printf("quarter carrier compared with itself: %zu elements in %.2f s\n", base.mesh.n_elements(), seconds);
}

}  // namespace
}  // namespace lamiflow::test
