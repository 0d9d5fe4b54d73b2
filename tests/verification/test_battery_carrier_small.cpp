/// A small version of the battery-carrier scene (geometry issue): a 500 x 400 x 40 mm tray,
/// quarter model, coarse charge. The same conditions as the full-scale run: the charge is
/// formed from flat with no inverted element, its bottom ends on the lower mold, the fibre
/// orientation changes where it forms the walls, and the press-force history is written.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include "core/element/hex8.hpp"
#include "tests/support/run_case.hpp"

namespace lamiflow::test {
namespace {

// SMALL_TRAY (tests/support/run_case.hpp): lumped scaling; the selective test below sets "columns".

// The centroid Jacobian stays positive, but that does not make the formed part sound: its corner
// scaled Jacobian (summary.json min_corner_jacobian) shows folded corners in the LFT (core/README.md,
// "Forming quality of the tray scenes"); the last test below checks that measure, not soundness.
TEST(BatteryCarrierSmall, FormsIntoTheTrayWithPositiveCentroidJacobians) {
  auto r = run_scene("battery_carrier.toml", SMALL_TRAY);
  const Simulation& s = *r->sim;
  const auto& h = s.history();
  // Closed to the 3 mm gap (the scene's volume check allows the LFT volume loss of the last
  // 1 mm of squeeze, see battery_carrier.toml).
  EXPECT_NEAR(h.at("gap").back(), 3.0, 1e-9);
  EXPECT_GT(h.at("press_force").back(), 0.0);
  ASSERT_GE(h.at("press_force").size(), 100u);
  const Frame& last = r->rec.frames.back();
  // No inverted or collapsed element.
  // No inverted element: J > 0 everywhere; the LFT loses volume in the last 1 mm of squeeze
  // (J down to about 0.4), the WFT hardly (J > 0.9).
  EXPECT_GT(*std::min_element(last.jac.begin(), last.jac.end()), 0.25);
  for (std::size_t e = 0; e < s.n_elements(); ++e)
    if (s.mesh().layer[e] == 1) {
      EXPECT_GT(last.jac[e], 0.9) << e;
    }
  // The charge's bottom lies on the lower mold where it has been pressed down: the nodes of
  // the bottom surface on the flat pocket bottom (|x| < 120, |y| < 80: 40 mm clear of the
  // bottom fillets and of the plan corners, where the charge wrinkles and lifts off at this
  // gap, as the seed reports for its Fig. 10(c)-(e)) are within 0.05 mm of the mold.
  const Mesh& m = s.mesh();
  int n = 0, on = 0;
  for (std::int32_t i : m.node_sets.at("bottom")) {
    if (std::abs(last.x[i]) > 120.0 || std::abs(last.y[i]) > 80.0) continue;
    const double p[3] = {last.x[i], last.y[i], last.z[i]};
    double nrm[3];
    const double d = s.tool(0).signed_distance(p, nrm);
    ++n;
    on += std::abs(d) < 0.05;
    if (std::getenv("LAMIFLOW_TEST_DEBUG") && std::abs(d) >= 0.05) std::printf("node %d at (%g, %g, %g): d = %g\n", i, p[0], p[1], p[2], d);
  }
  ASSERT_GT(n, 15);
  EXPECT_EQ(on, n);
  // ... and its top surface there on the upper mold (the final surfaces lie on the molds).
  int nt = 0, ont = 0;
  for (std::int32_t i : m.node_sets.at("top")) {
    if (std::abs(last.x[i]) > 120.0 || std::abs(last.y[i]) > 80.0) continue;
    const auto o = s.tool_offset(1);  // the upper mold at its final position
    const double p[3] = {last.x[i] - o[0], last.y[i] - o[1], last.z[i] - o[2]};
    double nrm[3];
    ++nt;
    ont += std::abs(s.tool(1).signed_distance(p, nrm)) < 0.05;
  }
  ASSERT_GT(nt, 15);
  EXPECT_EQ(ont, nt);
  // Fibre orientation: planar isotropic at the start; changed where the charge forms the
  // walls and corners (A11 - A22 away from 0), unchanged on the flat bottom centre.
  double change_max = 0.0, change_centre = 0.0;
  for (std::size_t e = 0; e < s.n_elements(); ++e) {
    if (m.layer[e] == 1) continue;  // WFT: no orientation
    const double dA = std::abs(last.A[0][e] - last.A[1][e]) + 2.0 * std::abs(last.A[3][e]);
    change_max = std::max(change_max, dA);
    double cx = 0.0, cy = 0.0;
    for (int a = 0; a < 8; ++a) {
      cx += 0.125 * last.x[m.hex[8 * e + a]];
      cy += 0.125 * last.y[m.hex[8 * e + a]];
    }
    if (cx < 40.0 && cy < 40.0) change_centre = std::max(change_centre, dA);
  }
  EXPECT_GT(change_max, 0.05);
  EXPECT_LT(change_centre, 0.5 * change_max);
  EXPECT_LE(std::abs(h.at("energy_error").back()) / h.at("external_work").back(), 0.01);
  // Quasi-static (the KE/IE < 5 %) over the second half: measured 3.9 % (below 5 %
  // from a 13 mm gap on).
  EXPECT_LT(r->summary.ke_ie_max_late, 0.05);
}

TEST(BatteryCarrierSmall, SelectiveMassFormsItWithLessInertia) {
  // The same tray with selective mass scaling by columns: the same conditions, and the
  // translational mass 6x smaller (measured 4.4e4 against 2.75e5), KE/IE over the second half
  // 1.4 % (lumped 3.9 %), below 5 % from a 33 mm gap on (lumped 13 mm).
  auto sets = SMALL_TRAY;
  sets.push_back("time.selective_mass=\"columns\"");
  auto r = run_scene("battery_carrier.toml", sets);
  const auto& h = r->sim->history();
  EXPECT_NEAR(h.at("gap").back(), 3.0, 1e-9);
  const Frame& last = r->rec.frames.back();
  EXPECT_GT(*std::min_element(last.jac.begin(), last.jac.end()), 0.25);
  EXPECT_LT(r->summary.added_mass_ratio, 1e5);
  EXPECT_GT(r->summary.selective_mass_ratio, 2e5);
  EXPECT_LT(r->summary.ke_ie_max_late, 0.025);
  EXPECT_GT(r->summary.quasi_static_gap, 20.0);
  EXPECT_LE(std::abs(h.at("energy_error").back()) / h.at("external_work").back(), 0.01);
  // Penetration: a column's contact condition is linear in the tool normal at the predicted
  // point, so a node that the column's motion slides over a fillet of the triangulated mold
  // can end slightly inside (pushed out the next step); measured 1.3e-3 mm (lumped: 1e-6).
  EXPECT_LE(*std::max_element(h.at("max_penetration").begin(), h.at("max_penetration").end()), 5e-3);
}

TEST(BatteryCarrierSmall, ElementQualityIsMeasuredAtTheCornersAndReported) {
  // The run's corner-quality figures (history min_corner_jacobian, summary) agree with the corner
  // scaled Jacobian recomputed here from each frame's positions (every frame is a history
  // sample), and the poor-element count of the summary is at least that of any frame. A
  // round-off bound (1e-12): the same formula on the same positions.
  auto r = run_scene("battery_carrier.toml", SMALL_TRAY);
  const Mesh& mesh = r->sim->mesh();
  const double limit = r->sim->spec().time.min_corner_jacobian;
  double worst = 2.0;
  long poor_max = 0;
  for (const Frame& f : r->rec.frames) {
    long poor = 0;
    for (std::size_t e = 0; e < mesh.n_elements(); ++e) {
      double x[8], y[8], z[8];
      for (int a = 0; a < 8; ++a) {
        const auto n = static_cast<std::size_t>(mesh.hex[8 * e + a]);
        x[a] = f.x[n];
        y[a] = f.y[n];
        z[a] = f.z[n];
      }
      const double q = hex8::corner_scaled_jacobian(x, y, z);
      worst = std::min(worst, q);
      poor += q < limit ? 1 : 0;
    }
    poor_max = std::max(poor_max, poor);
  }
  EXPECT_LE(r->summary.min_corner_jacobian, worst + 1e-12);
  EXPECT_GE(r->summary.poor_elements_max, poor_max);
  const auto& hq = r->sim->history().at("min_corner_jacobian");
  EXPECT_NEAR(*std::min_element(hq.begin(), hq.end()), r->summary.min_corner_jacobian, 1e-12);
  std::printf("[small tray] min corner scaled Jacobian %.3g (frames %.3g), poor elements at most %ld (frames %ld), inverted %ld of %zu\n",
              r->summary.min_corner_jacobian, worst, r->summary.poor_elements_max, poor_max,
              r->summary.inverted_elements_max, mesh.n_elements());
}

/// Recomputes, at every history sample, the worst corner scaled Jacobian with its element and
/// centroid, and the same for the first sample with an element below the limit.
class QualityProbe final : public OutputSink {
 public:
  void on_history(const Simulation& s) override {
    const Mesh& m = s.mesh();
    const double limit = s.spec().time.min_corner_jacobian;
    double low = 2.0;
    long e_low = -1, poor = 0;
    for (std::size_t e = 0; e < m.n_elements(); ++e) {
      double x[8], y[8], z[8];
      for (int a = 0; a < 8; ++a) {
        const auto n = static_cast<std::size_t>(m.hex[8 * e + a]);
        x[a] = s.x()[n], y[a] = s.y()[n], z[a] = s.z()[n];
      }
      const double q = hex8::corner_scaled_jacobian(x, y, z);
      poor += q < limit;
      if (q < low) low = q, e_low = static_cast<long>(e);
    }
    const auto centroid = [&](long e) {
      std::array<double, 3> c{0, 0, 0};
      for (int a = 0; a < 8; ++a) {
        const auto n = static_cast<std::size_t>(m.hex[8 * e + a]);
        c[0] += 0.125 * s.x()[n], c[1] += 0.125 * s.y()[n], c[2] += 0.125 * s.z()[n];
      }
      return c;
    };
    if (low < worst) worst = low, worst_element = e_low, worst_time = s.time(), worst_position = centroid(e_low);
    if (poor > 0 && first_time < 0.0) first_time = s.time(), first_element = e_low, first_position = centroid(e_low);
  }
  double worst = 2.0, worst_time = 0.0, first_time = -1.0;
  long worst_element = -1, first_element = -1;
  std::array<double, 3> worst_position{}, first_position{};
};

TEST(BatteryCarrierSmall, PoorElementWarningNamesTheFirstAndTheWorstElementWithTheirPositions) {
  // The run's warning and summary.json name the first element that fell below
  // time.min_corner_jacobian and the worst one, each with its position then: the same element,
  // time and centroid as an independent recomputation on every history sample (the same
  // formula on the same positions: round-off, 1e-9 mm).
  QualityProbe probe;
  Simulation sim(scene_model("battery_carrier.toml", SMALL_TRAY));
  const RunSummary s = sim.run(&probe);
  ASSERT_GT(s.poor_elements_max, 0);  // the small tray is not sound yet (core/README.md)
  EXPECT_EQ(s.first_poor_element, probe.first_element);
  EXPECT_EQ(s.first_poor_time, probe.first_time);
  EXPECT_EQ(s.min_corner_jacobian_element, probe.worst_element);
  EXPECT_EQ(s.min_corner_jacobian_time, probe.worst_time);
  for (int k = 0; k < 3; ++k) {
    EXPECT_NEAR(s.first_poor_position[k], probe.first_position[k], 1e-9);
    EXPECT_NEAR(s.min_corner_jacobian_position[k], probe.worst_position[k], 1e-9);
  }
  std::printf("[small tray] first poor element %ld at t = %.4g s, (%.4g, %.4g, %.4g) mm; worst %ld at t = %.4g s\n",
              s.first_poor_element, s.first_poor_time, s.first_poor_position[0], s.first_poor_position[1],
              s.first_poor_position[2], s.min_corner_jacobian_element, s.min_corner_jacobian_time);
}

TEST(BatteryCarrierSmall, IncompressibleLftStallsThePressShortOfTheFinalGap) {
  // Issue 16, item 2 on the small tray: the 4 mm laminate squeezed towards 3 mm. With the
  // seed's fixed kappa the LFT reaches the gap by losing volume (|J - 1| 0.60 measured); with
  // kappa_mode = "limit" it keeps within volume_tolerance = 0.03 at every history sample, the
  // force rises until a 1e6 N press (whole part: four quarters) holds at its capacity and
  // stalls, and the run ends there with the gap reached. It runs the scene's column remap of the
  // LFT layers (measured 3.86 mm, LFT 0.0212; fully Lagrangian 3.939 mm, LFT 0.0216).
  std::vector<std::string> fixed = SMALL_TRAY;
  fixed.push_back("time.max_volume_change=0.75");
  const auto lossy = run_scene("battery_carrier.toml", fixed);
  EXPECT_NEAR(lossy->sim->history().at("gap").back(), 3.0, 1e-9);
  EXPECT_GT(lossy->summary.max_volume_error_lft, 0.3);
  std::vector<std::string> sets = SMALL_TRAY;
  sets.insert(sets.end(), {"materials.lft.kappa_mode=\"limit\"", "materials.lft.volume_tolerance=0.03", "press.capacity=1e6",
                           "time.max_volume_change=0.5", "time.remap_interval=20"});  // the scene's LFT remap
  const auto r = run_scene("battery_carrier.toml", sets);
  EXPECT_TRUE(r->summary.press_stalled);
  EXPECT_GT(r->summary.gap_reached, 3.0 + 0.1);
  for (const double v : r->sim->history().at("max_volume_error_lft")) ASSERT_LE(v, 0.03);
  // The press control holds the whole part's force at the capacity (its inertia allowance, 5 %).
  EXPECT_LE(4.0 * r->sim->history().at("press_force").back(), 1e6 * 1.05);
  std::printf("[small tray] fixed kappa: LFT |J-1| %.3g at 3 mm; limit: stalled at %.4g mm, LFT |J-1| %.3g, all %.3g\n",
              lossy->summary.max_volume_error_lft, r->summary.gap_reached, r->summary.max_volume_error_lft,
              r->summary.max_volume_error);
}

TEST(BatteryCarrierSmall, ColumnRemapRunsWithTwoElementsThroughEachLayer) {
  // The reduced carrier of `lamiflow bench convergence` at its coarsest in-plane level (20 mm,
  // two elements through every layer, target_dt 5e-5 s, pressed to 4.2 mm), with the column
  // remap. Before the remap kept every moved column node out of the molds (not only the outer
  // one), a middle node of a layer crushed against the flange fillet was moved into it and came
  // back as a velocity kick: the run stopped on the energy check at t = 0.49 s (26.4 %). It now
  // completes; its energy balance is the Lagrangian run's (1.38 % measured, 1.26 % remapped:
  // the coarse mesh's folds at the fillets, not the remap), so the bound is the 2 % above both.
  // The crush test per element and the move guard are held by tests/unit/core/test_column_remap.cpp;
  // the finer levels that needed them take 10 s and 50 s (core/README.md "Column remap").
  std::vector<std::string> sets = SMALL_TRAY;
  sets.insert(sets.end(), {"layers[0].divisions=2", "layers[1].divisions=2", "layers[2].divisions=2",
                           "time.target_dt=5e-05", "press.final_gap=4.2", "time.remap_interval=20"});
  std::unique_ptr<CaseRun> r;
  ASSERT_NO_THROW(r = run_scene("battery_carrier.toml", sets));
  EXPECT_NEAR(r->summary.gap_reached, 4.2, 1e-9);
  EXPECT_LT(std::abs(r->summary.energy_balance_error), 0.02);
  const auto& e_remap = r->sim->history().at("remap_energy");
  EXPECT_NE(e_remap.back(), 0.0);  // the remap ran and moved material
  // The move guard's count (summary remaps_with_undo, remap_columns_undone; history
  // remap_columns_undone): at this level it acted in 308 of 2,430 remaps and undid 2,630 column
  // moves, as a temporary print had counted before the product did; 160 and 1,134 once the faces
  // between a column's elements carried material, 73 and 146 once the middle nodes went back to
  // their fractions of the column (2026-12-21).
  const RunSummary& s = r->summary;
  EXPECT_GT(s.remaps, 1000);
  EXPECT_GT(s.remaps_with_undo, 0);
  EXPECT_LT(s.remaps_with_undo, s.remaps);
  EXPECT_GE(s.remap_columns_undone, s.remaps_with_undo);
  EXPECT_EQ(static_cast<long>(r->sim->history().at("remap_columns_undone").back()), s.remap_columns_undone);
  std::printf("[small tray, 2 per layer, remap] energy balance %.3g, below 0.2: %ld, LFT |J-1| %.3g, remaps %ld, "
              "with an undo %ld, column moves undone %ld\n",
              r->summary.energy_balance_error, r->summary.poor_elements_max, r->summary.max_volume_error_lft, s.remaps,
              s.remaps_with_undo, s.remap_columns_undone);
}

}  // namespace
}  // namespace lamiflow::test
