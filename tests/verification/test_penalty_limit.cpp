/// kappa_mode = "limit" (core/simulation/penalty.cpp): the penalty is raised per element so
/// that |J - 1| stays within volume_tolerance whatever pressure the flow needs.
///
/// V1's single element (templates/scenes/single_element.toml: uniaxial compression at 1 mm/s
/// to half its height, planar A0 in x-z, closed form sigma_22 = -3 eta* v / h, p = eta* v / h)
/// with a penalty far too soft for it, kappa = 5 MPa: fixed, |J - 1| = p / kappa reaches
/// 2 eta* / 5 = 0.18 at the end (the closed form of the fixed penalty, checked below so that
/// the test can fail); limited to volume_tolerance = 0.03 the element holds |J - 1| <= 0.03 at
/// every history sample, and its stress follows the incompressible closed form to that volume
/// error (the bound 3 %: sigma_22 scales with 1/h, which the lost volume shifts by |J - 1|).
/// The raised kappa's stored energy is booked, so the energy balance still closes (1 %, as V1).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "tests/support/run_case.hpp"

namespace lamiflow::test {
namespace {

constexpr double ETA_E = 4.7, ETA_S = 0.094;
constexpr double ETA_STAR = ETA_S + (ETA_E - 3 * ETA_S) / 12.0;
constexpr double SOFT_KAPPA = 5.0;
constexpr double TOL_VOLUME = 0.03;
constexpr double TOL_STRESS_LIMITED = 0.03;
constexpr double TOL_ENERGY = 0.01;

TEST(PenaltyLimit, FixedSoftPenaltyLosesTheVolumeItsClosedFormSays) {
  auto r = run_scene("single_element.toml", {"materials.lft.kappa=5"});
  EXPECT_NEAR(r->summary.max_volume_error, 2.0 * ETA_STAR / SOFT_KAPPA, 0.02);
  EXPECT_GT(r->summary.max_volume_error, 3 * TOL_VOLUME);
}

TEST(PenaltyLimit, LimitedPenaltyHoldsTheVolumeAndTheIncompressibleStress) {
  auto r = run_scene("single_element.toml",
                     {"materials.lft.kappa=5", "materials.lft.kappa_mode=\"limit\"", "materials.lft.volume_tolerance=0.03"});
  EXPECT_LE(r->summary.max_volume_error, TOL_VOLUME);
  for (const double v : r->sim->history().at("max_volume_error")) EXPECT_LE(v, TOL_VOLUME);
  const Frame& last = r->rec.frames.back();
  EXPECT_NEAR(last.time, 0.5, 1e-12);
  EXPECT_NEAR(last.sig[1][0] / (-3.0 * ETA_STAR / 0.5), 1.0, TOL_STRESS_LIMITED);
  EXPECT_GT(r->sim->kappa()[0], 10.0 * SOFT_KAPPA) << "kappa was not raised";
  EXPECT_LE(std::abs(last_value(*r->sim, "energy_error")) / last_value(*r->sim, "external_work"), TOL_ENERGY);
  EXPECT_GT(last_value(*r->sim, "kappa_energy"), 0.0);
}

}  // namespace
}  // namespace lamiflow::test
