#pragma once
/// \file html_report.hpp
/// The run report: report/index.html and report/history.csv regenerated from results.h5 alone.
#include <string>

namespace lamiflow::reports {

/// Writes RUN_DIR/report/index.html (self-contained, offline) and RUN_DIR/report/history.csv.
/// Throws std::runtime_error when RUN_DIR/results.h5 cannot be read.
void write_report(const std::string& run_dir);

}  // namespace lamiflow::reports
