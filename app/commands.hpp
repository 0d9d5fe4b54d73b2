#pragma once
/// \file commands.hpp
/// The lamiflow commands as plain functions (CLI11 is confined to main.cpp).
#include <optional>
#include <string>
#include <vector>

namespace lamiflow::app {

struct RunOptions {
  std::string case_file;
  std::string output_dir;              ///< default: results/<case stem>
  std::vector<std::string> sets;       ///< --set key=value
  bool quiet = false;
  bool report = true;
};
/// `lamiflow run`: exit code 0 (done), 2 (bad input), 3 (unstable or failed run).
int run_case(const RunOptions& o);

/// `lamiflow check`: validates the case and builds the model without solving.
int check_case(const std::string& case_file, const std::vector<std::string>& sets);

struct BenchOptions {
  long elements = 500'000;
  long steps = 20;
  int threads = 0;                     ///< 0: OpenMP default
  std::string material = "suspension"; ///< suspension | orthotropic
  std::string viscosity = "iiso";      ///< iiso | tensor
  std::string closure = "quadratic";
};
/// `lamiflow bench kernel`: prints progress and, as its last line, one JSON object.
int bench_kernel(const BenchOptions& o);

/// `lamiflow report RUN_DIR`: regenerates report/index.html from results.h5.
int report_run(const std::string& run_dir);

}  // namespace lamiflow::app
