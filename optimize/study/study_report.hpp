#pragma once
/// \file study_report.hpp
/// Study outputs: the optimization history (history.csv, index.html with Chart.js plots,
/// optimum.json) and the DOE summary (summary.csv, summary.h5, index.html with main-effect and
/// scatter plots). The pages load only files in the study folder (chart.umd.min.js is the
/// report's vendored copy, templates/report/).
#include <string>
#include <vector>

#include "optimize/study/study.hpp"

namespace lamiflow::study {

/// One evaluation of an optimization (stage "search" on the coarse sets or "confirm" on the fine sets).
struct OptimizationRecord {
  std::string stage;
  std::vector<double> x;
  PointResult point;
  double objective = 0.0;
  std::vector<double> constraint_values;
  bool feasible = false;
};

struct OptimizationSummary {
  const StudyPlan* plan = nullptr;
  std::vector<double> result_x;
  std::string status, method;
  int evaluations = 0;
  double wall_seconds = 0.0;
  const OptimizationRecord* best = nullptr;  ///< the reported optimum (nullptr: none feasible)
};
void write_optimization_outputs(const std::string& dir, const OptimizationSummary& s,
                                const std::vector<OptimizationRecord>& history);

/// Why a study found no feasible point, from its evaluations: how many ran and failed, for
/// each constraint the range of its metric over the finished runs against its bound and how
/// many runs met it, and the gap the runs' presses reached (metric final_gap) when they have one.
/// E.g. "11 evaluations, 10 finished, 1 failed; fill >= 0.99: 0.538 to 0.578, met by 0 of 10;
/// max_shear <= 35: 3.67 to 15.3, met by 10 of 10; gap reached 3.86 to 3.87 mm".
std::string infeasibility_summary(const StudyPlan& p, const std::vector<OptimizationRecord>& history);

struct DoeSummary {
  const StudyPlan* plan = nullptr;
  const std::vector<DoePoint>* points = nullptr;
  const std::vector<PointResult>* results = nullptr;
  double wall_seconds = 0.0;
  int ranks = 1;
};
void write_doe_outputs(const std::string& dir, const DoeSummary& s);

/// The metrics shown in a DOE page when the plan names none ([output] metrics).
std::vector<std::string> default_doe_columns(const StudyPlan& p);

/// A CSV field: quoted (with doubled quotes) when it has a comma, quote or newline.
std::string csv_field(const std::string& s);

}  // namespace lamiflow::study
