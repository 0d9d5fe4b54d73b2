/// What a study that found no feasible point says about why (optimize/study/study_report.hpp
/// infeasibility_summary): the constraint ranges over the finished runs against their bounds,
/// the failed runs, and the gap the presses reached. Written after the battery-carrier plan
/// (templates/studies/battery_carrier_optimize.toml) ended with "no feasible point" and nothing
/// more: every run's press had stalled at its capacity short of the final gap.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "optimize/study/study_report.hpp"

using namespace lamiflow::study;

namespace {

OptimizationRecord record(const std::string& status, double fill, double shear, double gap) {
  OptimizationRecord r;
  r.point.status = status;
  r.constraint_values = {fill, shear};
  if (status == "done") r.point.metrics["final_gap"] = gap;
  return r;
}

}  // namespace

TEST(StudyInfeasible, NamesEachConstraintsRangeAndTheGapReached) {
  StudyPlan p;
  p.constraints = {{"fill", 0.99, 1e300}, {"max_shear", -1e300, 35.0}};
  const std::vector<OptimizationRecord> h = {record("done", 0.578, 4.59, 3.8616), record("failed", NAN, NAN, 0.0),
                                             record("done", 0.538, 36.0, 3.8702), record("done", 0.556, 15.3, 3.8650)};
  const std::string s = infeasibility_summary(p, h);
  EXPECT_NE(s.find("4 evaluations, 3 finished, 1 failed"), std::string::npos) << s;
  EXPECT_NE(s.find("fill >= 0.99: 0.538 to 0.578, met by 0 of 3"), std::string::npos) << s;
  EXPECT_NE(s.find("max_shear <= 35: 4.59 to 36, met by 2 of 3"), std::string::npos) << s;
  EXPECT_NE(s.find("gap reached 3.86 to 3.87 mm"), std::string::npos) << s;
}

TEST(StudyInfeasible, SaysSoWhenNoRunFinished) {
  StudyPlan p;
  p.constraints = {{"fill", 0.99, 1e300}};
  const std::vector<OptimizationRecord> h = {record("failed", NAN, NAN, 0.0)};
  const std::string s = infeasibility_summary(p, h);
  EXPECT_NE(s.find("1 evaluation, 0 finished, 1 failed; fill >= 0.99: no value"), std::string::npos) << s;
  EXPECT_EQ(s.find("gap reached"), std::string::npos) << s;
}
