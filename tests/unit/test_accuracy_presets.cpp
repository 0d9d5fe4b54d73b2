/// Accuracy presets (time.accuracy, core/time/accuracy.cpp): the inputs the V10 rule reads from
/// a model, the target it derives, that an explicit target_dt is kept, and bad names.
#include <gtest/gtest.h>

#include <cmath>

#include "core/materials/suspension.hpp"
#include "core/time/accuracy.hpp"
#include "tests/support/run_case.hpp"

namespace lamiflow::test {
namespace {

ModelSpec squeeze_model(std::vector<std::string> sets) {
  sets.push_back("output.progress_seconds=0");
  return geometry::make_model(app::read_case(scene("squeeze_disk.toml"), sets));
}

TEST(AccuracyPresets, RuleReadsTheSqueezeFromTheModel) {
  const ModelSpec m = squeeze_model({"time.target_dt=0"});
  const InertiaTarget t = inertia_target_dt(m, accuracy_inertia_budget("standard"));
  EXPECT_NEAR(t.r0, 20.0, 1e-9);    // quarter disk: the centre on the symmetry planes x = 0, y = 0
  EXPECT_NEAR(t.h0, 4.0, 1e-12);
  EXPECT_NEAR(t.h_end, 4.0 - 2.05, 1e-12);  // press bc: h0 - v end_time
  EXPECT_NEAR(t.speed, 1.0, 1e-12);
  EXPECT_NEAR(t.eta_star, 0.094 + (4.7 - 3 * 0.094) / 12.0, 1e-12);
  // Dynamic scaling: the largest term is at the final gap, rho = 16 eta* eps h_end^4 / (v R0^2 h0^3).
  const double rho = 16.0 * t.eta_star * 1e-2 * std::pow(t.h_end, 4) / (1.0 * 400.0 * 64.0);
  EXPECT_NEAR(t.rho / rho, 1.0, 1e-9);
  // The target is the safety factor times the stable step of the thinnest element at that density.
  EXPECT_GT(t.target_dt, 0.0);
  EXPECT_NEAR(m.time.target_dt, t.target_dt, 1e-18);
  // The budgets scale the density, and (viscous limit) the step, linearly.
  const InertiaTarget d = inertia_target_dt(m, accuracy_inertia_budget("draft"));
  const InertiaTarget f = inertia_target_dt(m, accuracy_inertia_budget("fine"));
  EXPECT_NEAR(d.rho / t.rho, 5.0, 1e-9);
  EXPECT_NEAR(f.rho / t.rho, 0.2, 1e-9);
  EXPECT_NEAR(d.target_dt / t.target_dt, 5.0, 1e-2);  // kappa dt^2 is 1e-3 of 2 E_v dt here
}

TEST(AccuracyPresets, ExplicitTargetIsKept) {
  for (const char* a : {"draft", "standard", "fine"}) {
    const ModelSpec m = squeeze_model({std::string("time.accuracy=\"") + a + "\""});
    EXPECT_EQ(m.time.target_dt, 4e-5) << a;  // the scene's own target
  }
}

TEST(AccuracyPresets, BadNameIsAnInputError) {
  EXPECT_THROW(squeeze_model({"time.accuracy=\"best\""}), app::CaseError);
  EXPECT_THROW(accuracy_inertia_budget("best"), std::invalid_argument);
}

TEST(AccuracyPresets, NeedsAPress) {
  // A block with mass scaling and no press (no press bc, no press tool): the rule cannot apply.
  const char* text = R"(
[mesh]
type = "block"
[materials.lft]
type = "suspension"
[time]
end_time = 0.1
mass_scaling = "fixed"
)";
  EXPECT_THROW(geometry::make_model(app::parse_case(text, "no_press.toml")), std::invalid_argument);
}

}  // namespace
}  // namespace lamiflow::test
