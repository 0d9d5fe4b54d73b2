/// The column remap of the LFT layers in the production loop (time.remap_interval;
/// core/mesh/column_remap.hpp): a strip of the seed's laminate squeezed between platens
/// (tests/data/cases/laminate_strip.toml), where the suspension can leave only by shearing
/// relative to the woven layer. Fully Lagrangian, its columns tilt over near the free edge
/// (measured: up to 20 elements below a corner scaled Jacobian of 0.2, 6 inverted); with the
/// remap only the outermost element column, which stays Lagrangian as the flow front, does.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/element/hex8.hpp"
#include "core/mesh/element_nodes.hpp"
#include "tests/support/run_case.hpp"

namespace lamiflow::test {
namespace {

/// Energy balance of a quasi-static squeeze: the Lagrangian run's error is 1.4e-4 of the work,
/// the remapped one's 1.7e-4 (its booked remap energy included); 1e-3 leaves a margin.
constexpr double TOL_ENERGY = 1e-3;
/// The two discretisations of one squeeze: the final press force differs by 4.4 % (the remap
/// advects A and the material with a first-order donor cell); 8 % bounds it.
constexpr double TOL_FORCE = 0.08;

std::unique_ptr<CaseRun> run_strip(long remap_interval, const std::vector<std::string>& extra = {}) {
  std::vector<std::string> sets{"output.progress_seconds=0", "time.remap_interval=" + std::to_string(remap_interval)};
  sets.insert(sets.end(), extra.begin(), extra.end());
  const std::string file = std::string(LAMIFLOW_SOURCE_DIR) + "/tests/data/cases/laminate_strip.toml";
  return run_model(geometry::make_model(app::read_case(file, sets)));
}

/// Elements of the last frame below a corner scaled Jacobian of 0.2, and the largest element
/// centroid x among them (mm).
std::pair<int, double> poor_elements(const CaseRun& r) {
  const Simulation& s = *r.sim;
  int n = 0;
  double x_min = 1e300;
  for (std::size_t e = 0; e < s.n_elements(); ++e) {
    double x[8], y[8], z[8];
    gather_hex_nodes(s.mesh().hex, s.x(), s.y(), s.z(), e, x, y, z);
    if (hex8::corner_scaled_jacobian(x, y, z) < 0.2) {
      ++n;
      x_min = std::min(x_min, s.element_centroid(e)[0]);
    }
  }
  return {n, x_min};
}

TEST(ColumnRemapRun, LaminateStripSqueezedFromUnderTheWovenLayerKeepsItsColumns) {
  const auto lag = run_strip(0);
  const auto ale = run_strip(20);
  const auto [n_lag, x_lag] = poor_elements(*lag);
  const auto [n_ale, x_ale] = poor_elements(*ale);
  // Lagrangian: the tilt reaches into the strip (measured 20 elements, from x = 72 mm on).
  EXPECT_GE(n_lag, 12);
  // Remapped: only the flow front's element column (x > 95 mm; 2 per LFT layer) is poor.
  EXPECT_LE(n_ale, 4);
  if (n_ale > 0) {
    EXPECT_GT(x_ale, 95.0);
  }
  for (const auto* r : {lag.get(), ale.get()}) {
    const auto& h = r->sim->history();
    EXPECT_LT(std::abs(h.at("energy_error").back()), TOL_ENERGY * h.at("external_work").back());
  }
  const double f_lag = lag->sim->history().at("press_force").back();
  const double f_ale = ale->sim->history().at("press_force").back();
  EXPECT_NEAR(f_ale / f_lag, 1.0, TOL_FORCE);
  // The material crossed faces (the remap did something) and none was lost: on flat platens the
  // boundary faces sweep nothing.
  EXPECT_GT(ale->sim->history().at("remap_energy").size(), 0u);
  EXPECT_LT(std::abs(ale->sim->history().at("remap_boundary_volume").back()), 1e-6);
}

TEST(ColumnRemapRun, ElementQualityIsAlsoCountedBehindTheFlowFrontsBand) {
  // The band is the two element columns at the free edge x = 100 mm (5 mm elements: centroids
  // beyond x = 90 mm), not the symmetry planes x = 0 and y = 0, 10 nor the platens' faces. The
  // Lagrangian strip's tilt reaches behind it (measured: 12 of its 20 poor elements), the
  // remapped strip's poor elements are all in it (its 4).
  const auto lag = run_strip(0);
  const auto ale = run_strip(20);
  const Simulation& s = *lag->sim;
  const Mesh& m = s.mesh();
  std::size_t in_band = 0;
  for (std::size_t e = 0; e < s.n_elements(); ++e) {
    double xc = 0.0;
    for (int a = 0; a < 8; ++a) xc += 0.125 * m.x[static_cast<std::size_t>(m.hex[8 * e + static_cast<std::size_t>(a)])];
    EXPECT_EQ(s.front_band()[e] != 0, xc > 90.0) << "element " << e << " at x = " << xc;
    in_band += s.front_band()[e];
  }
  EXPECT_EQ(in_band, 2u * 2u * 4u);  // 2 columns x 2 across y x 4 through the thickness
  // The last sample's count behind the band is the last state's, counted here from the positions.
  for (const auto* r : {lag.get(), ale.get()}) {
    const Simulation& q = *r->sim;
    long behind = 0;
    for (std::size_t e = 0; e < q.n_elements(); ++e) {
      double x[8], y[8], z[8];
      gather_hex_nodes(q.mesh().hex, q.x(), q.y(), q.z(), e, x, y, z);
      if (!q.front_band()[e] && hex8::corner_scaled_jacobian(x, y, z) < 0.2) ++behind;
    }
    EXPECT_EQ(static_cast<long>(q.history().at("poor_elements_behind_front").back()), behind);
    EXPECT_LE(r->summary.poor_elements_behind_front_max, r->summary.poor_elements_max);
    EXPECT_LE(r->summary.inverted_elements_behind_front_max, r->summary.inverted_elements_max);
  }
  EXPECT_GE(lag->summary.poor_elements_behind_front_max, 8);
  EXPECT_LT(lag->summary.poor_elements_behind_front_max, lag->summary.poor_elements_max);
  EXPECT_EQ(ale->summary.poor_elements_behind_front_max, 0);
  EXPECT_GT(ale->summary.poor_elements_max, 0);
}

TEST(ColumnRemapRun, TwoElementsThroughEachLftLayerKeepTheirColumnsToo) {
  // The strip with two elements through each LFT layer (four through the woven one). The middle
  // nodes of a layer can zig-zag along it at constant element volumes (one element of a column
  // thicker, the next column's thinner), which only the hourglass control resists; the shear
  // out from under the woven layer drives it. Measured, elements below 0.2 behind the front's
  // band at most: Lagrangian 64 (80 in all); remapped with the middle nodes kept where they lie
  // along their column line, as before 2026-12-21, 34 (50); with them put back at their
  // reference fractions of the column, 0 (12 in all, in the band).
  const std::vector<std::string> two{"layers[0].divisions=2", "layers[1].divisions=4", "layers[2].divisions=2"};
  const auto lag = run_strip(0, two);
  const auto ale = run_strip(20, two);
  EXPECT_GE(lag->summary.poor_elements_behind_front_max, 32);
  EXPECT_EQ(ale->summary.poor_elements_behind_front_max, 0);
  EXPECT_LE(ale->summary.poor_elements_max, 2 * 2 * 2 * 2);  // the band: 2 columns x 2 across y x 2 x 2 layers
  for (const auto* r : {lag.get(), ale.get()}) {
    const auto& h = r->sim->history();
    EXPECT_LT(std::abs(h.at("energy_error").back()), TOL_ENERGY * h.at("external_work").back());
  }
  EXPECT_NEAR(ale->sim->history().at("press_force").back() / lag->sim->history().at("press_force").back(), 1.0,
              TOL_FORCE);
}

TEST(ColumnRemapRun, AnLftRingPastTheWovenEdgeTakesTheFrontAndEveryElementStaysSound) {
  // mesh.woven_edge_rings = 1: the woven layer's last element column (x = 95-100 mm) is LFT, so
  // the LFT squeezed out from under the woven layer flows into a region that fills the gap, and
  // the flow front there is a free column that the remap keeps straight. Measured: no element
  // below 0.2 in any sample (the worst corner scaled Jacobian of the run 0.995), against 4 with
  // the layers ending together (the wedge of the previous tests: 12.1 mm past the woven edge
  // over 0.77 mm); LFT max |J - 1| 0.017; the front's boundary sweeps added 0.41 mm^3 to the
  // 2,100 mm^3 of LFT (2e-4: they cancel to first order).
  const auto ring = run_strip(20, {"mesh.woven_edge_rings=1"});
  const Simulation& s = *ring->sim;
  std::size_t ring_elements = 0;
  for (std::size_t e = 0; e < s.n_elements(); ++e) {
    double xc = 0.0, zc = 0.0;
    for (int a = 0; a < 8; ++a) {
      const auto n = static_cast<std::size_t>(s.mesh().hex[8 * e + static_cast<std::size_t>(a)]);
      xc += 0.125 * s.mesh().x[n];
      zc += 0.125 * s.mesh().z[n];
    }
    if (xc > 95.0 && zc > 1.0 && zc < 3.0) {
      ++ring_elements;
      EXPECT_EQ(s.mesh().layer[e], 0) << e;  // the LFT layer below the woven one
    }
  }
  EXPECT_EQ(ring_elements, 4u);  // 2 across y x 2 through the woven layer
  // Sound in every sample, with a margin for the build: the run's worst is 0.995.
  EXPECT_EQ(ring->summary.poor_elements_max, 0);
  EXPECT_GT(ring->summary.min_corner_jacobian, 0.9);
  EXPECT_LE(ring->summary.max_volume_error_lft, 0.03);  // issue 16 item 2
  const auto& h = s.history();
  EXPECT_LT(std::abs(h.at("energy_error").back()), TOL_ENERGY * h.at("external_work").back());
  // The front's sweeps cancel to first order: 2e-4 of the LFT measured, 1e-3 allowed.
  EXPECT_LT(std::abs(h.at("remap_boundary_volume").back()), 1e-3 * 2100.0);
  // The squeeze is the same one: the final press force within TOL_FORCE of the strip whose
  // layers end together (measured 7.6 % lower: the woven layer is 5 % shorter).
  const auto plain = run_strip(20);
  EXPECT_NEAR(h.at("press_force").back() / plain->sim->history().at("press_force").back(), 1.0, TOL_FORCE);
}

TEST(ColumnRemapRun, AWovenEdgeRingNeedsAWovenAndAnLftLayer) {
  const std::string file = std::string(LAMIFLOW_SOURCE_DIR) + "/tests/data/cases/laminate_strip.toml";
  try {
    geometry::make_model(app::read_case(file, {"mesh.woven_edge_rings=1", "layers[1].material=lft"}));
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("mesh.woven_edge_rings = 1: needs a woven (orthotropic) and a suspension layer"),
              std::string::npos)
        << e.what();
  }
}

}  // namespace
}  // namespace lamiflow::test
