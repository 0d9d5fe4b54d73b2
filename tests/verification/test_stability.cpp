/// Stability stress tests (issue 8): the quick variant of every group of app/stability.cpp
/// (`lamiflow bench stability --quick`; the full sweep is `lamiflow bench stability`, its
/// table is in the README). Each case ends on its closed form within the tolerance named in
/// app/stability.cpp, or, where the case allows it, with a clean SimulationError (step,
/// element, finite position); a NaN, an unclear error or a finished run off its closed form
/// fails.
#include <gtest/gtest.h>

#include <string>

#include "app/stability.hpp"

namespace lamiflow::test {
namespace {

void run_group(const std::string& group) {
  int n = 0;
  for (const app::StabilityCase& c : app::stability_cases(true)) {
    if (c.group != group) continue;
    ++n;
    const app::StabilityResult r = app::run_stability_case(c, std::string(LAMIFLOW_SOURCE_DIR) + "/templates/scenes");
    EXPECT_TRUE(r.pass) << c.group << " = " << c.parameter << ": " << r.outcome << " (error " << r.error << ", tolerance "
                        << r.tol << "): " << r.detail;
  }
  EXPECT_GT(n, 0) << "no quick case in group " << group;
}

TEST(Stability, TimeStepFactor) { run_group("time step factor"); }
TEST(Stability, ViscosityRatio) { run_group("eta_E/eta_S"); }
TEST(Stability, PenaltyKappa) { run_group("kappa (MPa)"); }
TEST(Stability, ElementAspectRatio) { run_group("aspect ratio"); }
TEST(Stability, CompressionToTenPercent) { run_group("compression to 10 %"); }
TEST(Stability, SharpMoldCorners) { run_group("sharp corners"); }
TEST(Stability, OrientationAtTheEdgeOfTheAdmissibleSet) { run_group("orientation edge"); }
TEST(Stability, PressSpeed) { run_group("press speed (mm/s)"); }
TEST(Stability, AccuracyPresetsKeepTheirInertiaBudget) { run_group("accuracy preset"); }

TEST(Stability, StepFarAboveTheEstimateStopsWithACleanError) {
  // The 10x case must not finish: it has to stop with an error naming step, element, position.
  for (const app::StabilityCase& c : app::stability_cases(true)) {
    if (c.group != "time step factor" || c.parameter != "10") continue;
    const app::StabilityResult r = app::run_stability_case(c, std::string(LAMIFLOW_SOURCE_DIR) + "/templates/scenes");
    EXPECT_EQ(r.outcome, "clean error") << r.detail;
    EXPECT_NE(r.detail.find("element"), std::string::npos) << r.detail;
    return;
  }
  ADD_FAILURE() << "the 10x time step case is missing";
}

}  // namespace
}  // namespace lamiflow::test
