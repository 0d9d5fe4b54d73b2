#pragma once
/// \file commands.hpp
/// The lamiflow commands as plain functions (CLI11 is confined to main.cpp).
#include <optional>
#include <string>
#include <vector>

#include "reports/html_report.hpp"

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
  std::vector<int> threads{0};         ///< 0: OpenMP default; several: they take turns step by step
  std::string material = "suspension"; ///< suspension | orthotropic
  std::string viscosity = "iiso";      ///< iiso | tensor
  std::vector<std::string> isa{"auto"};  ///< element kernels: auto | avx512 | avx2 (chunk_kernels.hpp); several take turns
  std::string closure = "quadratic";
};
/// `lamiflow bench kernel`: prints progress and, as its last line, one JSON object.
int bench_kernel(const BenchOptions& o);

struct SqueezeBenchOptions {
  std::vector<double> target_dt{1e-5, 2e-5, 4e-5, 8e-5, 1.6e-4};  ///< mass-scaling targets (s)
  std::vector<int> meshes{1, 2, 4};  ///< refinement levels: core = ring = 2 n, layers = n
  std::vector<int> inplane;          ///< core = ring divisions (with `layers`: their cross product replaces `meshes`)
  std::vector<int> layers;           ///< elements through the 4 mm
  std::vector<std::string> accuracy; ///< presets (time.target_dt = 0) instead of `target_dt`
  std::vector<std::string> sets;     ///< overrides in every row (closure, scheme, ...)
  int threads = 1;
};
/// `lamiflow bench squeeze`: run time against error for V3(a) (templates/scenes/squeeze_disk.toml):
/// force error against the inertia-free closed form for several mass scalings and meshes.
int bench_squeeze(const SqueezeBenchOptions& o, const std::string& scene);

/// `lamiflow geometry CASE.toml -o DIR`: builds the charge mesh and the molds and writes them
/// (charge.msh/.vtu, <tool>.msh/.stl/.vtu) without solving.
int geometry_case(const std::string& case_file, const std::string& output_dir, const std::vector<std::string>& sets);

/// `lamiflow history RUN_DIR|results.h5`: the /history datasets as CSV on stdout (every column,
/// or the named ones), every `every`-th sample.
int history_csv(const std::string& run, const std::vector<std::string>& columns, long every);

/// `lamiflow report RUN_DIR`: regenerates report/ (and results.pvd, vtk/) from results.h5.
int report_run(const std::string& run_dir, const reports::ReportOptions& options = {});

}  // namespace lamiflow::app
