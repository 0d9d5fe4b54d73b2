#pragma once
/// \file commands.hpp
/// The lamiflow commands as plain functions (CLI11 is confined to main.cpp).
#include <optional>
#include <string>
#include <vector>

#include "reports/html_report.hpp"

namespace lamiflow::app {

/// Exit codes of every command (README "Reliability").
enum ExitCode : int {
  exit_ok = 0,
  exit_bad_input = 2,          ///< command line or case: the message names file, key, value and range
  exit_simulation_failure = 3, ///< the run stopped on an instability (results.h5 has /failure)
  exit_io_failure = 4,         ///< a write failed (full disk, file size limit, a directory in the way)
  exit_interrupted = 130,      ///< SIGINT or SIGTERM: the run stopped cleanly, status "interrupted"
};

struct RunOptions {
  std::string case_file;
  std::string output_dir;              ///< default: results/<case stem>
  std::vector<std::string> sets;       ///< --set key=value
  bool quiet = false;
  bool report = true;
  bool overwrite = false;              ///< replace another run's files in output_dir (else refused)
  std::string restart_dir;             ///< --restart: continue the run in this folder (no case file, no --set)
};
/// `lamiflow run`: exit code 0 (done), 2 (bad input, or output_dir holds another run without
/// `overwrite`), 3 (unstable run), 4 (a write failed), 130 (SIGINT/SIGTERM: the run ends after
/// the current step, writes its last frame and the status "interrupted").
int run_case(const RunOptions& o);

/// `lamiflow run --restart RUN_DIR` (run_case with restart_dir): rebuilds the model from
/// RUN_DIR/resolved.toml, loads the last complete restart state of RUN_DIR/results.h5, drops
/// the frames and history written after it and finishes the run as run_case does. Refuses
/// (exit 2, naming the file and why) a folder without a restartable state, a completed run, a
/// run that failed on an instability, a case that is not the run's, and a case file, --set or
/// --overwrite given with it.
int restart_case(const RunOptions& o);

/// `lamiflow check`: validates the case and builds the model without solving.
int check_case(const std::string& case_file, const std::vector<std::string>& sets);

struct BenchOptions {
  long elements = 500'000;
  long steps = 20;
  std::vector<int> threads{0};         ///< 0: OpenMP default; several: they take turns step by step
  std::string material = "suspension"; ///< suspension | orthotropic
  std::string viscosity = "iiso";      ///< iiso | tensor
  std::string hourglass = "physical";  ///< physical | viscous (suspension hourglass model)
  std::vector<std::string> isa{"auto"};  ///< element kernels: auto | avx512 | avx2 (chunk_kernels.hpp); several take turns
  std::string closure = "quadratic";
  std::string model = "jeffery";  ///< orientation model of the suspension (published parameters)
};
/// `lamiflow bench kernel`: prints progress and, as its last line, one JSON object.
int bench_kernel(const BenchOptions& o);

/// `lamiflow geometry CASE.toml -o DIR`: builds the charge mesh and the molds and writes them
/// (charge.msh/.vtu, <tool>.msh/.stl/.vtu) without solving.
int geometry_case(const std::string& case_file, const std::string& output_dir, const std::vector<std::string>& sets);

/// `lamiflow history RUN_DIR|results.h5`: the /history datasets as CSV on stdout (every column,
/// or the named ones), every `every`-th sample.
int history_csv(const std::string& run, const std::vector<std::string>& columns, long every);

struct ExportOptions {
  std::string run;                     ///< RUN_DIR or its results.h5
  std::string output;                  ///< -o FILE
  std::string format = "abaqus";       ///< abaqus | vtk | lsdyna
  int frame = -1;                      ///< -1: the last frame
  std::vector<std::string> sets;       ///< --set on the run's resolved case ([structure] keys)
};
/// `lamiflow export RUN_DIR --format F -o FILE`: the formed part as a structural model
/// (reports/structural_export.hpp). The [structure] keys come from the run's resolved case and
/// `sets`; missing fibre or matrix properties are an error naming the keys (exit 2), an output
/// that cannot be written exit 4.
int export_run(const ExportOptions& o);

struct MapOptions {
  std::string run;                     ///< RUN_DIR or its results.h5
  std::string target;                  ///< TARGET.inp | TARGET.msh
  std::string output;                  ///< -o OUT.inp (and OUT.map.json beside it)
  int frame = -1;                      ///< -1: the last frame
  int points = 4;                      ///< sample points per direction of a target element
  std::vector<std::string> sets;       ///< --set on the run's resolved case ([structure] keys)
};
/// `lamiflow map RUN_DIR TARGET -o OUT.inp`: the molding result averaged onto a structural
/// mesh (reports/structural_map.hpp, geometry/target_mesh.hpp). Exit 2 on bad input (missing
/// fibre or matrix properties naming the keys, an unreadable target naming file, line and the
/// admissible element types, target elements outside the formed part naming them and their
/// positions), 4 when the output cannot be written.
int map_run(const MapOptions& o);

struct StructureOptions {
  std::string run;                     ///< RUN_DIR or its results.h5
  std::string output;                  ///< -o DIR; empty: RUN_DIR/structure (the report's)
  int frame = -1;                      ///< -1: the last frame
  std::vector<std::string> sets;       ///< --set on the run's resolved case ([structure] keys)
};
/// `lamiflow structure RUN_DIR`: the case's [structure.load] solved by CalculiX on the formed
/// part (reports/structural_solve.hpp). Exit 2 on bad input (no load, a set, missing fibre or
/// matrix properties naming the keys), 3 when CalculiX refuses the part or fails (its message
/// printed), 4 when an output cannot be written.
int structure_run(const StructureOptions& o);

/// `lamiflow report RUN_DIR`: regenerates report/ (and results.pvd, vtk/) from results.h5.
int report_run(const std::string& run_dir, const reports::ReportOptions& options = {});

}  // namespace lamiflow::app
