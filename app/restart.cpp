/// \file restart.cpp
/// `lamiflow run --restart RUN_DIR`: continue a run that was interrupted, killed or stopped by
/// a failed write from the last complete restart state in its results.h5 (README
/// "Reliability", reports/README.md "Restart").
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "app/case_file.hpp"
#include "app/commands.hpp"
#include "app/run_common.hpp"
#include "geometry/model_builder.hpp"
#include "reports/results_file.hpp"
#include "reports/results_sink.hpp"

namespace lamiflow::app {
namespace fs = std::filesystem;

namespace {

// What the restart takes from the run's folder, read before results.h5 is opened for writing.
struct SavedRun {
  std::string resolved;  ///< resolved.toml
  reports::RestartMark mark;
  SimulationState state;
  std::map<std::string, std::vector<double>> history;  ///< up to the state
  std::vector<double> nodes;
  std::vector<std::int64_t> hexahedra;
  std::string restarts;  ///< the attribute `restarts` so far
};

// A refusal: exit 2 with a message that names the file and why.
struct Refusal {
  std::string message;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw Refusal{fmt::format("{}: cannot be read", p.string())};
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

SavedRun read_saved_run(const fs::path& dir) {
  const fs::path h5 = dir / "results.h5", toml = dir / "resolved.toml";
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw Refusal{fmt::format("{}: no such folder: nothing to restart", dir.string())};
  if (!fs::is_regular_file(h5, ec))
    throw Refusal{fmt::format("{}: no such file: nothing to restart (the run wrote no results)", h5.string())};
  if (!fs::is_regular_file(toml, ec))
    throw Refusal{fmt::format("{}: no such file: the run's case is needed to rebuild its model", toml.string())};
  SavedRun run;
  run.resolved = read_text(toml);
  try {
    const reports::ResultsReader r(h5.string());
    const std::string status = r.status();
    if (status == reports::k_status_completed)
      throw Refusal{fmt::format("{}: the run completed (status \"completed\"): nothing to restart", h5.string())};
    if (status == reports::k_status_failed && r.has_failure() && r.failure().kind != "io")
      throw Refusal{fmt::format(
          "{}: the run failed on an instability at step {} (/failure): a restart would fail the same way; change the "
          "case and run it anew",
          h5.string(), r.failure().step)};
    run.mark = r.restart_mark();
    if (run.mark.slot < 0)
      throw Refusal{fmt::format(
          "{}: no restart state (/restart): it is written with every frame, and the run stopped before its first "
          "(or the file was written by a lamiflow without restarts)",
          h5.string())};
    if (r.attribute("resolved_case") != run.resolved)
      throw Refusal{fmt::format(
          "{}: the case does not match: it differs from the case the run was started with (attribute resolved_case of "
          "{}); restore it, or start a new run",
          toml.string(), h5.string())};
    run.state = r.restart_state(run.mark);
    for (const std::string& name : r.history_names()) {
      std::vector<double> v = r.history(name);
      if (v.size() < static_cast<std::size_t>(run.mark.history_samples))
        throw Refusal{fmt::format("{}: /history/{} has {} samples, the restart state needs {}", h5.string(), name,
                                  v.size(), run.mark.history_samples)};
      v.resize(static_cast<std::size_t>(run.mark.history_samples));
      run.history.emplace(name, std::move(v));
    }
    run.nodes = r.mesh_nodes();
    run.hexahedra = r.mesh_hexahedra();
    run.restarts = r.attribute("restarts");
  } catch (const reports::IoError& e) {
    throw Refusal{fmt::format("cannot restart from it: {}", e.what())};
  }
  return run;
}

// The model rebuilt from resolved.toml must be the run's: the same mesh, bit for bit, in the
// solver's order (a changed tool file, or another mesher, would give another model).
void check_mesh(const Simulation& sim, const SavedRun& run, const fs::path& h5) {
  const Mesh& m = sim.mesh();
  bool same = run.nodes.size() == 3 * m.n_nodes() && run.hexahedra.size() == m.hex.size();
  for (std::size_t i = 0; same && i < m.n_nodes(); ++i)
    same = run.nodes[3 * i] == m.x[i] && run.nodes[3 * i + 1] == m.y[i] && run.nodes[3 * i + 2] == m.z[i];
  for (std::size_t i = 0; same && i < m.hex.size(); ++i) same = run.hexahedra[i] == m.hex[i];
  if (!same)
    throw Refusal{fmt::format(
        "{}: the case does not match: the model rebuilt from resolved.toml ({} nodes, {} elements) is not the run's "
        "mesh ({} nodes, {} elements, or other positions)",
        h5.string(), m.n_nodes(), m.n_elements(), run.nodes.size() / 3, run.hexahedra.size() / 8)};
}

}  // namespace

int restart_case(const RunOptions& o) {
  const fs::path dir = o.restart_dir;
  const fs::path h5 = dir / "results.h5", toml = dir / "resolved.toml";
  std::unique_ptr<Simulation> sim;
  SavedRun run;
  try {
    if (!o.case_file.empty())
      throw Refusal{fmt::format("--restart takes the case from {}: give no case file ({})", toml.string(), o.case_file)};
    if (!o.sets.empty()) throw Refusal{"--restart continues the run's own case: --set cannot change it"};
    if (o.overwrite) throw Refusal{"--restart and --overwrite exclude each other (--overwrite clears the run)"};
    std::error_code ec1, ec2;
    if (!o.output_dir.empty() && fs::weakly_canonical(o.output_dir, ec1) != fs::weakly_canonical(dir, ec2))
      throw Refusal{fmt::format("-o {}: a restart writes into its run's folder {}", o.output_dir, dir.string())};
    run = read_saved_run(dir);
    ModelSpec spec;
    try {
      // As the run read it; tool files keep the paths the resolved case holds.
      spec = geometry::make_model(parse_case(run.resolved, toml.string()));
    } catch (const std::exception& e) {
      throw Refusal{fmt::format("{}: {}", toml.string(), e.what())};
    }
    if (o.quiet) spec.output.progress_seconds = 0.0;
    try {
      sim = std::make_unique<Simulation>(std::move(spec));
    } catch (const std::exception& e) {
      throw Refusal{fmt::format("{}: {}", toml.string(), e.what())};
    }
    check_mesh(*sim, run, h5);
    try {
      sim->restore(run.state, std::move(run.history));
    } catch (const std::invalid_argument& e) {
      throw Refusal{fmt::format("{}: the case does not match: {}", h5.string(), e.what())};
    }
  } catch (const Refusal& r) {
    fmt::print(stderr, "error: {}\n", r.message);
    return exit_bad_input;
  }
  if (!o.quiet) {
    print_model(*sim, toml.string());
    fmt::print(stderr, "restart: {} from step {}, t = {:.6g} s (frames kept: {}, history samples kept: {})\n",
               dir.string(), sim->step(), sim->time(), run.mark.frames, run.mark.history_samples);
  }
  std::unique_ptr<reports::ResultsSink> sink;
  try {
    sink = std::make_unique<reports::ResultsSink>(h5.string(), run.resolved, run.mark, run.restarts);
  } catch (const reports::IoError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_io_failure;
  }
  return drive_run(o, dir.string(), *sim, sink);
}

}  // namespace lamiflow::app
