/// `lamiflow kappa`: the single-element model of seed A2.2 derived from a process case, the
/// adaptive kappa of Eq. (19), its average and the fixed-kappa rerun.
#include <gtest/gtest.h>

#include <cmath>

#include "app/case_file.hpp"
#include "optimize/characterize/kappa_tool.hpp"

using namespace lamiflow;

namespace {
std::string path(const std::string& rel) { return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/" + rel; }
}  // namespace

// The V1 scene is the seed's model itself: the derived element is the same 1 mm cube,
// compressed along y by 0.5 mm in 0.5 s, A0 = diag(0.5, 0, 0.5) (Eq. 18).
TEST(Kappa, SingleElementSceneIsTheSeedModel) {
  const characterize::KappaModel m = characterize::kappa_element_model(app::read_case(path("scenes/single_element.toml")), "");
  EXPECT_DOUBLE_EQ(m.h0, 1.0);
  EXPECT_NEAR(m.stroke, 0.5, 1e-9);
  EXPECT_EQ(m.process_axis, 1);
  EXPECT_EQ(m.element.materials.at("lft").A0, (std::vector<double>{0.5, 0.0, 0.5, 0.0, 0.0, 0.0}));
  EXPECT_DOUBLE_EQ(m.element.time.end_time, 0.5);
}

// A press case: the element is the 4 mm charge, loaded along y for the case's z; the planar
// isotropic A0 in x-y becomes Eq. (18)'s diag(0.5, 0, 0.5). The press reaches 2 mm after
// 0.1 s ramp + 1.95 mm at 1 mm/s = 2.05 s. Tolerance 1e-3 s: the press kinematics are
// integrated with 2e5 steps.
TEST(Kappa, PressCaseGivesTheChargeElement) {
  const characterize::KappaModel m = characterize::kappa_element_model(app::read_case(path("data/kappa/charge_press.toml")), "");
  EXPECT_DOUBLE_EQ(m.h0, 4.0);
  EXPECT_EQ(m.process_axis, 2);
  EXPECT_NEAR(m.stroke, 2.0, 1e-12);
  EXPECT_NEAR(m.element.time.end_time, 2.05, 1e-3);
  EXPECT_EQ(m.element.materials.at("lft").A0, (std::vector<double>{0.5, 0.0, 0.5, 0.0, 0.0, 0.0}));
}

// On the seed's conditions (V1 scene). What the lagged Eq. (19) gives is reported, not tuned
// (core/README.md "Known limitations"): kappa jumps from 88.7 to ~1070 MPa and decays to ~160 MPa
// (with the orientation-dependent stable step; with the former orientation-free estimate, a
// 2.8x smaller step, it peaked at ~800 and decayed to ~40 MPa: the lagged update depends on
// the step).
// Asserted:
// - the fixed-kappa rerun obeys the penalty law: 1 - J = p / kappa at the end (tolerance 1e-3
//   rel: the reported pressure includes the bulk viscosity, ~1e-4 of it here);
// - both runs stay near the incompressible closed form sigma22 = -3 eta* v/h after the
//   start-up; the error is of the order of the volume loss (2.2 % adaptive, 0.6 % fixed):
//   measured 3.1 % and 0.2 %, bounds 5 % and 1 %;
// - the stress difference of the two runs, 3.0 % measured, below 5 %;
// - regression: the time average 507.4 MPa and final adaptive volume loss 0.576 % (measured
//   with the orientation-dependent step; 156.8 MPa and 2.23 % with the former estimate),
//   within 2 % and 0.1 %: the lagged update depends on the step sequence, so a change of the
//   solver's step shows here.
TEST(Kappa, AdaptiveKappaAndTheFixedRerunOnTheSeedConditions) {
  characterize::KappaOptions o;
  o.case_file = path("scenes/single_element.toml");
  const auto r = characterize::analyze_kappa(o, app::read_case);
  EXPECT_DOUBLE_EQ(r.kappa_initial, 88.7);
  EXPECT_GT(r.kappa_max, 400.0);
  EXPECT_LT(r.fixed.J.back(), 1.0);
  const double p = r.fixed.pressure.back(), j = r.fixed.J.back();
  EXPECT_NEAR((1.0 - j) * r.kappa_average / p - 1.0, 0.0, 1e-3);
  EXPECT_LT(r.closed_form_error_adaptive, 0.05);
  EXPECT_LT(r.closed_form_error_fixed, 0.01);
  EXPECT_LT(r.stress_difference_rel, 0.05);
  EXPECT_NEAR(r.kappa_average / 507.4 - 1.0, 0.0, 0.02);
  EXPECT_NEAR(r.final_volume_error_adaptive, 0.00576, 0.001);
  std::printf("[ measured ] kappa average %.4g MPa, stress difference %.3g %%, volume loss %.3g %% / %.3g %%\n",
              r.kappa_average, 100 * r.stress_difference_rel, 100 * r.final_volume_error_adaptive,
              100 * r.final_volume_error_fixed);
}

TEST(Kappa, CaseWithoutPressOrWithTwoSuspensionsIsRefused) {
  const std::string base =
      "[mesh]\ntype = \"block\"\n[mesh.block]\nsize = [1, 1, 2]\n[[layers]]\nmaterial = \"a\"\nthickness = 1\n"
      "[[layers]]\nmaterial = \"b\"\nthickness = 1\n[materials.a]\ntype = \"suspension\"\n[materials.b]\n"
      "type = \"suspension\"\n[time]\nend_time = 1\n";
  try {
    characterize::kappa_element_model(app::parse_case(base, "two.toml"), "");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("several suspension materials (a, b)"), std::string::npos) << e.what();
  }
  try {
    characterize::kappa_element_model(app::parse_case(base, "two.toml"), "a");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("no press"), std::string::npos) << e.what();
  }
}
