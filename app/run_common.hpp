#pragma once
/// \file run_common.hpp
/// Private to app/: what a new run (commands.cpp) and a restarted one (restart.cpp) share.
#include <memory>
#include <string>

#include "app/commands.hpp"
#include "core/simulation.hpp"
#include "reports/results_sink.hpp"

namespace lamiflow::app {

/// The model's size, stable step and element kernels (stderr).
void print_model(const Simulation& sim, const std::string& case_file);

/// `lamiflow run` once the model is built and results.h5 is open: the run under SIGINT and
/// SIGTERM handling, its errors, summary.json, the warnings, the report. Returns the exit code
/// (run_case's). `sink` is closed before the report reads the file.
int drive_run(const RunOptions& o, const std::string& dir, Simulation& sim, std::unique_ptr<reports::ResultsSink>& sink);

}  // namespace lamiflow::app
