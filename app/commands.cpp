#include "app/commands.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <atomic>
#include <signal.h>

#include <csignal>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <limits>
#include <omp.h>

#include "app/case_file.hpp"
#include "app/run_common.hpp"
#include "geometry/model_builder.hpp"
#include "optimize/bench/stability.hpp"
#include "core/case.hpp"
#include "core/benchmark_block.hpp"
#include "core/element/chunk_kernels.hpp"
#include "core/simulation.hpp"
#include "core/element/hex8.hpp"
#include "core/time/accuracy.hpp"
#include "geometry/tray.hpp"
#include "reports/file_io.hpp"
#include "reports/stop_signals.hpp"
#include "reports/html_report.hpp"
#include "reports/results_file.hpp"
#include "reports/results_sink.hpp"
#include "reports/structural_export.hpp"
#include "reports/structural_map.hpp"
#include "reports/structural_solve.hpp"
#include "geometry/target_mesh.hpp"
#include "reports/vtk_export.hpp"

namespace lamiflow::app {
namespace fs = std::filesystem;

void print_model(const Simulation& sim, const std::string& case_file) {
  const StableStepReport& r = sim.stable_step_report();
  fmt::print(stderr,
             "{}: {} elements, {} nodes, {} materials\n"
             "  stable step (physical density): wave {:.3e} s, viscous {:.3e} s, combined {:.3e} s "
             "(element {})\n  step used: {:.3e} s\n  element kernels: {} ({} elements per pack)\n",
             case_file, sim.n_elements(), sim.n_nodes(), sim.spec().materials.size(), r.wave, r.viscous,
             r.combined, r.limiting_element, r.used, kernel::chunk_kernels().isa, kernel::chunk_kernels().width);
}

namespace {

// SIGINT and SIGTERM while a run is going: the handler only sets an atomic flag, which the
// run loop reads between steps (Simulation::set_stop_request). SA_RESETHAND: a second signal
// ends the process at once. The previous handlers come back when the run is over.
std::atomic<bool> g_stop{false};
volatile std::sig_atomic_t g_signal = 0;
static_assert(std::atomic<bool>::is_always_lock_free, "the stop flag is set in a signal handler");

extern "C" void on_stop_signal(int sig) {
  g_signal = sig;
  g_stop.store(true, std::memory_order_relaxed);
}

class StopSignals {
 public:
  StopSignals() : m_scope(cleared()) {}
  const std::atomic<bool>& flag() const { return g_stop; }
  int signal() const { return g_signal; }

 private:
  /// The flags are cleared before the handler is installed: a signal in between is not lost.
  static void (*cleared())(int) {
    g_stop.store(false);
    g_signal = 0;
    return on_stop_signal;
  }
  reports::ScopedStopSignals m_scope;
};

/// An error of reading a case or building its model, naming the case file (the reader's own
/// messages begin with it already).
std::string case_error(const std::string& file, const std::string& what) {
  return what.rfind(file, 0) == 0 ? what : file + ": " + what;
}

/// The directions in which nothing holds the model (core/bc_check.cpp) and layers too coarse
/// through their thickness for a curved mold (core/resolution_check.cpp), as warnings.
void print_input_warnings(const Case& c, const ModelSpec& spec) {
  for (const std::string& w : bc_support_warnings(c, spec)) fmt::print(stderr, "warning: {}\n", w);
  for (const std::string& w : resolution_warnings(c, spec)) fmt::print(stderr, "warning: {}\n", w);
}

const char* verdict_word(const reports::ReportSummary& r) {
  return r.feasible ? "feasible" : r.determined ? "not feasible" : "not determined";
}

}  // namespace

namespace {

/// The run's resolved case (results.h5 attribute resolved_case) with `sets` on top.
Case resolved_case(const fs::path& path, const std::vector<std::string>& sets) {
  std::string resolved;
  {
    const reports::ResultsReader r(path.string());
    resolved = r.attribute("resolved_case");
  }
  if (resolved.empty()) throw std::invalid_argument(fmt::format("{}: no resolved case (attribute resolved_case)", path.string()));
  return parse_case(resolved, path.string() + " (resolved_case)", sets);
}

/// The [structure] options of a run's resolved case `c`, shared by export, map and structure:
/// every suspension (LFT) material needs fibre and matrix properties, else the error names
/// the keys (`command` names the command in it).
reports::StructuralExportOptions structure_options(const fs::path& path, const Case& c, const char* command) {
  const StructureSection& st = c.structure;
  reports::StructuralExportOptions eo;
  eo.model = stiffness::parse_model(st.model);
  eo.max_materials = st.max_materials;
  eo.wft = st.wft;
  validate(eo.wft, "structure.wft");
  for (const auto& [mname, m] : c.materials) {
    if (m.type != "suspension") continue;
    std::vector<std::string> missing;
    if (st.fibre_modulus <= 0) missing.push_back("structure.lft.fibre_modulus (MPa, > 0; E-glass 72000)");
    if (st.fibre_poisson <= -1) missing.push_back("structure.lft.fibre_poisson (-1 < nu < 0.5; E-glass 0.22)");
    if (st.matrix_modulus <= 0) missing.push_back("structure.lft.matrix_modulus (MPa, > 0; PP 1500)");
    if (st.matrix_poisson <= -1) missing.push_back("structure.lft.matrix_poisson (-1 < nu < 0.5; PP 0.35)");
    if (st.fibre_volume_fraction < 0) missing.push_back("structure.lft.fibre_volume_fraction (0 <= f < 1; seed 0.20)");
    const double a = st.aspect_ratio > 0 ? st.aspect_ratio : m.aspect_ratio;
    if (!(a > 0))
      missing.push_back(fmt::format("structure.lft.aspect_ratio or materials.{}.aspect_ratio (>= 1)", mname));
    if (!missing.empty())
      throw std::invalid_argument(fmt::format(
          "{}: the {} needs the LFT's fibre and matrix properties (material '{}'); not given: {}. "
          "Set them in [structure.lft] of the case or with --set, e.g. --set structure.lft.fibre_modulus=72000",
          path.string(), command, mname, fmt::join(missing, "; ")));
    reports::LftMaterialSpec spec;
    spec.constituents = {st.fibre_modulus, st.fibre_poisson, st.matrix_modulus, st.matrix_poisson, st.fibre_volume_fraction, a};
    stiffness::validate(spec.constituents, "structure.lft");
    spec.closure = orientation::parse_closure(st.closure == "material" ? m.closure : st.closure);
    eo.lft.emplace(mname, spec);
  }
  return eo;
}

reports::StructuralExportOptions structure_options(const fs::path& path, const std::vector<std::string>& sets, const char* command) {
  return structure_options(path, resolved_case(path, sets), command);
}

/// [structure.load] of a case as the solver's load case.
reports::StructuralLoad structural_load(const StructureSection& st) {
  reports::StructuralLoad l;
  l.clamp = st.clamp;
  l.symmetry = st.symmetry;
  for (int d = 0; d < 3; ++d) l.force[d] = st.force.at(d);
  l.force_on = st.force_on;
  l.pressure = st.pressure;
  l.pressure_on = st.pressure_on;
  l.tolerance = st.set_tolerance;
  return l;
}

/// The body of a post-processing command (export, map, structure) with its exit codes: an
/// output that cannot be written (reports::IoError) exits 4, any other exception (bad input:
/// the case keys, the command line, a target mesh, an unreadable results file) exits 2.
template <class Body>
int with_exit_codes(Body&& body) {
  try {
    return body();
  } catch (const reports::IoError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_io_failure;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_bad_input;
  }
}

fs::path results_path(const std::string& run) {
  const fs::path path = fs::is_directory(run) ? fs::path(run) / "results.h5" : fs::path(run);
  if (!fs::exists(path)) throw std::invalid_argument(fmt::format("{}: no such results file", path.string()));
  return path;
}

/// After a completed run whose case has [structure.load]: the load case solved into
/// RUN_DIR/structure for the report (`lamiflow structure`). Its failures are warnings: the
/// molding run stands, and the report says why the structure was not solved.
void solve_structure_of_run(const std::string& dir, bool quiet) {
  const fs::path path = fs::path(dir) / "results.h5";
  try {
    const Case c = resolved_case(path, {});
    if (!c.structure.has_load()) return;
    const reports::StructuralSolution s =
        reports::solve_structure(path.string(), (fs::path(dir) / "structure").string(), structure_options(path, c, "structure"), structural_load(c.structure));
    if (!s.solved) fmt::print(stderr, "warning: the structural load case was not solved: {}\n", s.why);
    else if (!quiet) fmt::print(stderr, "{}", s.text());
  } catch (const std::exception& e) {
    fmt::print(stderr, "warning: the structural load case was not solved: {}\n", e.what());
    try {
      reports::record_structural_failure((fs::path(dir) / "structure").string(), path.string(), e.what());
    } catch (const std::exception&) {  // the report then says there is no load case
    }
  }
}

}  // namespace

int drive_run(const RunOptions& o, const std::string& dir, Simulation& sim, std::unique_ptr<reports::ResultsSink>& sink) {
  sim.set_progress([](const Progress& p) {
    const std::string press = p.has_press ? fmt::format("  gap {:.4g} mm  force {:.4g} N", p.gap, p.force) : "";
    fmt::print(stderr, "step {:>9}  t {:.5g} s ({:5.1f} %)  dt {:.3g} s{}  KE/IE {:.2e}  ETA {:.0f} s\n", p.step, p.time,
               100.0 * p.fraction, p.dt, press, p.ke_ie, p.eta_seconds);
  });
  const std::string h5 = (fs::path(dir) / "results.h5").string();
  int rc = exit_ok;
  RunSummary s;
  int stop_signal = 0;
  try {
    const StopSignals stop;  // SIGINT/SIGTERM end the run after the current step
    sim.set_stop_request(&stop.flag());
    try {
      s = sim.run(sink.get());
    } catch (...) {
      sim.set_stop_request(nullptr);
      throw;
    }
    sim.set_stop_request(nullptr);
    stop_signal = stop.signal();
  } catch (const SimulationError& e) {
    fmt::print(stderr, "error: {}\n  results.h5 keeps the frames written before the failure and /failure\n", e.what());
    rc = exit_simulation_failure;
  } catch (const reports::IoError& e) {
    const bool recorded = sink->on_io_failure(sim, e.what());
    fmt::print(stderr, "error: {}\n  the run stopped at step {}, t = {:.6g} s; {}\n", e.what(), sim.step(), sim.time(),
               recorded ? "results.h5 keeps the frames written before, the status \"failed\" and /failure"
                        : "results.h5 may be damaged (HDF5 failed; its status still says \"running\")");
    rc = exit_io_failure;
  }
  if (rc == exit_ok && s.interrupted) {
    fmt::print(stderr,
               "interrupted: {} at step {}, t = {:.6g} s; results.h5 keeps the frames to here (the last at this time) "
               "and the status \"interrupted\"\n",
               stop_signal == SIGTERM ? "SIGTERM" : "SIGINT", s.steps, s.time);
    rc = exit_interrupted;
  }
  if (rc == exit_ok || rc == exit_interrupted) {
    // Quasi-static check: a mass-scaled run whose kinetic energy is a sizeable share of the work
    // answers for the scaled density, not the material (core/README.md "Stability stress tests").
    const double ke_ratio = s.ke_w_max_late;
    if (ke_ratio > optimize::QUASI_STATIC_KE_RATIO)
      fmt::print(stderr,
                 "warning: the run is inertia-dominated: kinetic energy / external work = {:.3g} in its second half "
                 "(> {:g}); forces and flow include inertia of the mass-scaled density (added mass {:.3g}): "
                 "lower time.target_dt or the press speed\n",
                 ke_ratio, optimize::QUASI_STATIC_KE_RATIO, s.added_mass_ratio);
    try {
      reports::write_summary_json((fs::path(dir) / "summary.json").string(), s, kernel::chunk_kernels().isa,
                                  sim.spec().time.min_corner_jacobian);
    } catch (const reports::IoError& e) {
      fmt::print(stderr, "error: {}\n", e.what());
      rc = exit_io_failure;
    }
    if (s.press_stalled)
      fmt::print(stderr,
                 "warning: the press stalled at its capacity press.capacity = {:.4g} N at a gap of {:.4g} mm, short of the "
                 "final gap {:.4g} mm: the part cannot be closed there with this charge and press\n",
                 sim.spec().press.capacity, s.gap_reached, sim.spec().press.final_gap);
    if (s.poor_elements_max > 0)
      fmt::print(stderr,
                 "warning: element quality: up to {} elements had a corner scaled Jacobian below time.min_corner_jacobian = {:g} "
                 "({} with an inverted corner); the first at t = {:.4g} s, element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm; "
                 "the worst, {:.3g}, element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm at t = {:.4g} s; behind the flow front's "
                 "band (the charge's outer {} element rings) up to {} ({} inverted): the formed part is not sound\n",
                 s.poor_elements_max, sim.spec().time.min_corner_jacobian, s.inverted_elements_max, s.first_poor_time,
                 s.first_poor_element, sim.mesh().layer[static_cast<std::size_t>(s.first_poor_element)],
                 s.first_poor_position[0], s.first_poor_position[1], s.first_poor_position[2], s.min_corner_jacobian,
                 s.min_corner_jacobian_element, sim.mesh().layer[static_cast<std::size_t>(s.min_corner_jacobian_element)],
                 s.min_corner_jacobian_position[0], s.min_corner_jacobian_position[1], s.min_corner_jacobian_position[2],
                 s.min_corner_jacobian_time, FRONT_BAND_RINGS, s.poor_elements_behind_front_max,
                 s.inverted_elements_behind_front_max);
    if (!o.quiet) {
      const double w = std::max(s.wall_seconds, 1e-12);
      fmt::print(stderr,
                 "done: {} steps, {:.3f} s wall (elements {:.1f} %, contact {:.1f} %, nodes {:.1f} %, output {:.1f} %), "
                 "{:.3g} element-cycles/s, energy balance error {:.3g} %, max |J-1| {:.3g}, added mass {:.3g}{}\n",
                 s.steps, s.wall_seconds, 100.0 * s.element_seconds / w, 100.0 * s.contact_seconds / w,
                 100.0 * s.node_seconds / w, 100.0 * s.output_seconds / w, s.element_cycles_per_second,
                 100 * s.energy_balance_error, s.max_volume_error, s.added_mass_ratio,
                 s.selective_mass_ratio > 0.0 ? fmt::format(" (translational; relative modes {:.3g})", s.selective_mass_ratio)
                                              : std::string());
      fmt::print(stderr, "quasi-static check: KE/IE {:.3g} at the end, at most {:.3g} over the second half{}\n", s.ke_ie_final,
                 s.ke_ie_max_late,
                 std::isfinite(s.quasi_static_gap) ? fmt::format(", below 5 % from a {:.4g} mm gap on", s.quasi_static_gap) : std::string());
    }
  }
  const bool broken = sink->broken();
  sink.reset();  // results.h5 closed before the report reads it
  // After a failed write the disk is full or the file damaged: no report (`lamiflow report`
  // writes it once there is room again).
  if (o.report && !broken && rc == exit_ok) solve_structure_of_run(dir, o.quiet);
  if (o.report && !broken && rc != exit_io_failure) {
    try {
      const reports::ReportSummary r = reports::write_report(dir);
      if (!o.quiet) {
        if (!r.images_note.empty()) fmt::print(stderr, "note: no images: {}\n", r.images_note);
        fmt::print(stderr, "report: {} ({}; {} images, {} VTK frames, {:.2f} s)\n", r.index_html, verdict_word(r),
                   r.images, r.vtk_frames, r.seconds);
      }
    } catch (const std::exception& e) {
      fmt::print(stderr, "warning: report not written: {}\n", e.what());
    }
  }
  if (!o.quiet) fmt::print(stderr, "results: {}\n", h5);
  return rc;
}

int run_case(const RunOptions& o) {
  if (!o.restart_dir.empty()) return restart_case(o);
  Case c;
  ModelSpec spec;
  try {
    c = read_case(o.case_file, o.sets);
    spec = geometry::make_model(c);
    print_input_warnings(c, spec);
    // The structural load case after the run needs the LFT's fibre and matrix properties:
    // missing ones are named now, not after the run.
    if (c.structure.has_load()) (void)structure_options(o.case_file, c, "structural load case ([structure.load])");
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", case_error(o.case_file, e.what()));
    return exit_bad_input;
  }
  const std::string dir = o.output_dir.empty() ? (fs::path("results") / fs::path(o.case_file).stem()).string() : o.output_dir;
  if (!o.overwrite && reports::holds_run(dir)) {
    fmt::print(stderr,
               "error: {} holds another run's output (results.h5, summary.json, report/, ...): choose another -o, "
               "--overwrite to replace it, or `lamiflow run --restart {}` to continue it\n",
               dir, dir);
    return exit_bad_input;
  }
  const std::string resolved = resolved_toml(c);
  try {
    if (o.overwrite) reports::clear_run(dir);
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw reports::IoError("cannot create the output folder '" + dir + "': " + ec.message());
    reports::write_file_atomic((fs::path(dir) / "resolved.toml").string(), resolved);
  } catch (const reports::IoError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_io_failure;
  }
  if (o.quiet) spec.output.progress_seconds = 0.0;
  std::unique_ptr<Simulation> sim;
  try {
    sim = std::make_unique<Simulation>(std::move(spec));
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}: {}\n", o.case_file, e.what());
    return exit_bad_input;
  }
  if (!o.quiet) print_model(*sim, o.case_file);
  const std::string h5 = (fs::path(dir) / "results.h5").string();
  std::unique_ptr<reports::ResultsSink> sink;
  try {
    sink = std::make_unique<reports::ResultsSink>(h5, resolved);
  } catch (const reports::IoError& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return exit_io_failure;
  }
  return drive_run(o, dir, *sim, sink);
}

int check_case(const std::string& case_file, const std::vector<std::string>& sets) {
  try {
    Case c = read_case(case_file, sets);
    ModelSpec spec = geometry::make_model(c);
    print_input_warnings(c, spec);
    if (c.structure.has_load()) (void)structure_options(case_file, c, "structural load case ([structure.load])");
    Simulation sim(std::move(spec));
    print_model(sim, case_file);
    if (sim.spec().time.mass_scaling != MassScaling::off && !(c.time.target_dt > 0.0)) {
      const InertiaTarget t = inertia_target_dt(sim.spec(), accuracy_inertia_budget(c.time.accuracy));
      fmt::print(stderr,
                 "  time.accuracy = \"{}\": target_dt {:.3e} s for a V10 inertia term <= {:g} (speed {:g} mm/s at the "
                 "worst gap, flow radius {:.4g} mm, thickness {:.4g} mm, final gap {:.4g} mm, eta* {:.4g} MPa s)\n",
                 c.time.accuracy, t.target_dt, accuracy_inertia_budget(c.time.accuracy), t.speed, t.r0, t.h0, t.h_end,
                 t.eta_star);
    }
    fmt::print(stderr, "ok: {} is valid\n", case_file);
    return 0;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", case_error(case_file, e.what()));
    return 2;
  }
}

int geometry_case(const std::string& case_file, const std::string& output_dir, const std::vector<std::string>& sets) {
  try {
    const Case c = read_case(case_file, sets);
    const auto t0 = std::chrono::steady_clock::now();
    const ModelSpec spec = geometry::make_model(c);
    const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const std::string dir = output_dir.empty() ? (fs::path("results") / fs::path(case_file).stem() / "geometry").string() : output_dir;
    fs::create_directories(dir);
    geometry::write_msh(spec.mesh, (fs::path(dir) / "charge.msh").string());
    {
      // The charge for ParaView: hexahedra with their layer and material ids.
      const Mesh& m = spec.mesh;
      std::vector<double> pts(3 * m.n_nodes());
      for (std::size_t i = 0; i < m.n_nodes(); ++i) pts[3 * i] = m.x[i], pts[3 * i + 1] = m.y[i], pts[3 * i + 2] = m.z[i];
      const std::vector<std::int64_t> hex(m.hex.begin(), m.hex.end());
      std::vector<std::int32_t> material(m.n_elements());
      for (std::size_t e = 0; e < m.n_elements(); ++e) material[e] = spec.element_material.empty() ? 0 : spec.element_material[e];
      reports::write_mesh_vtu((fs::path(dir) / "charge.vtu").string(), pts, hex, 8, {{"layer", m.layer}, {"material", material}});
    }
    for (const ToolSpec& t : spec.tools) {
      if (t.shape != ToolShape::mesh) continue;
      geometry::write_surface_msh(t.surface, (fs::path(dir) / (t.name + ".msh")).string());
      write_stl(t.surface, (fs::path(dir) / (t.name + ".stl")).string());
      std::vector<double> pts;
      std::vector<std::int64_t> tri;
      for (const auto& v : t.surface.vertices) pts.insert(pts.end(), v.begin(), v.end());
      for (const auto& f : t.surface.triangles) tri.insert(tri.end(), f.begin(), f.end());
      reports::write_mesh_vtu((fs::path(dir) / (t.name + ".vtu")).string(), pts, tri, 3);
    }
    fmt::print(stderr, "{}: charge {} hexahedra, {} nodes; {} tools; built in {:.2f} s; written to {}\n", case_file,
               spec.mesh.n_elements(), spec.mesh.n_nodes(), spec.tools.size(), seconds, dir);
    return 0;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", case_error(case_file, e.what()));
    return 2;
  }
}

int report_run(const std::string& run_dir, const reports::ReportOptions& options) {
  try {
    const reports::ReportSummary r = reports::write_report(run_dir, options);
    if (!r.images_note.empty() && options.images) fmt::print(stderr, "warning: no images: {}\n", r.images_note);
    fmt::print(stderr, "report: {} ({}; {} images, {} VTK frames, 3D view {} frames {:.1f} MB in {:.2f} s: read {:.2f}, metrics {:.2f}, VTK {:.2f}, images {:.2f}, 3D view {:.2f})\n",
               r.index_html, verdict_word(r), r.images, r.vtk_frames, r.view3d_frames, 1e-6 * static_cast<double>(r.view3d_bytes), r.seconds,
               r.read_seconds, r.metrics_seconds, r.vtk_seconds, r.image_seconds, r.view3d_seconds);
    return 0;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
}


int export_run(const ExportOptions& o) {
  return with_exit_codes([&] {
    const fs::path path = results_path(o.run);
    reports::StructuralExportOptions eo = structure_options(path, o.sets, "export");
    eo.format = o.format;
    eo.frame = o.frame;
    const auto t0 = std::chrono::steady_clock::now();
    const reports::StructuralExportSummary s = reports::export_structure(path.string(), o.output, eo);
    fmt::print("{}wrote {} ({}) in {:.2f} s\n", s.text(), o.output, o.format,
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return exit_ok;
  });
}

int map_run(const MapOptions& o) {
  return with_exit_codes([&] {
    const auto t0 = std::chrono::steady_clock::now();
    const fs::path path = results_path(o.run);
    reports::StructuralMapOptions mo;
    mo.structure = structure_options(path, o.sets, "map");
    mo.structure.frame = o.frame;
    mo.points = o.points;
    const geometry::TargetMesh target = geometry::read_target_mesh(o.target);
    const reports::StructuralMap m = reports::map_run(path.string(), target, o.output, mo);
    // The run's report lists the maps made from it (report section "Structure").
    {
      const fs::path rec = path.parent_path() / "maps" / (fs::path(o.output).stem().string() + ".map.json");
      fs::create_directories(rec.parent_path());
      reports::write_file_atomic(rec.string(), m.json());
    }
    fmt::print("map: {} target {} ({} nodes) from frame {} (t = {:.6g} s), {} material cards\n{}wrote {} and {} in {:.2f} s\n",
               target.n_elements(), target.shells ? "shells" : "solids", target.n_nodes(), m.frame, m.time, m.card_local.size(),
               m.table(), o.output, reports::map_json_path(o.output),
               std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    return exit_ok;
  });
}

int structure_run(const StructureOptions& o) {
  return with_exit_codes([&] {
    const fs::path path = results_path(o.run);
    const Case c = resolved_case(path, o.sets);
    if (!c.structure.has_load())
      throw std::invalid_argument(fmt::format(
          "{}: the case has no [structure.load]: give supports and a load, e.g. --set 'structure.load.clamp=[\"xmin\"]' "
          "--set 'structure.load.force=[0, 0, -100]' (templates/README.md [structure.load])",
          path.string()));
    check_structure_load(c.structure);
    reports::StructuralExportOptions eo = structure_options(path, c, "structure");
    eo.frame = o.frame;
    const std::string dir = o.output.empty() ? (path.parent_path() / "structure").string() : o.output;
    const reports::StructuralSolution s = reports::solve_structure(path.string(), dir, eo, structural_load(c.structure));
    fmt::print("{}wrote {} (part.inp, structure.vtu, structure.json) in {:.2f} s\n", s.text(), dir, s.seconds);
    return s.solved ? exit_ok : exit_simulation_failure;
  });
}

int history_csv(const std::string& run, const std::vector<std::string>& columns, long every) {
  try {
    const std::filesystem::path path = std::filesystem::is_directory(run) ? std::filesystem::path(run) / "results.h5" : std::filesystem::path(run);
    const reports::ResultsReader r(path.string());
    const std::vector<std::string> names = r.history_names();
    std::vector<std::string> cols = columns;
    if (cols.empty()) {
      cols.push_back("time");
      for (const std::string& n : names)
        if (n != "time") cols.push_back(n);
    }
    std::vector<std::vector<double>> data;
    std::size_t rows = 0;
    for (const std::string& c : cols) {
      if (std::find(names.begin(), names.end(), c) == names.end())
        throw std::runtime_error(fmt::format("{}: no history '{}' (admissible: {})", path.string(), c, fmt::join(names, ", ")));
      data.push_back(r.history(c));
      rows = std::max(rows, data.back().size());
    }
    fmt::print("{}\n", fmt::join(cols, ","));
    const std::size_t step = static_cast<std::size_t>(std::max(1L, every));
    for (std::size_t i = 0; i < rows; i += step) {
      for (std::size_t c = 0; c < data.size(); ++c)
        fmt::print("{}{:.9g}", c ? "," : "", i < data[c].size() ? data[c][i] : std::numeric_limits<double>::quiet_NaN());
      fmt::print("\n");
    }
    return 0;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
}

int bench_kernel(const BenchOptions& o) {
  std::vector<int> thread_list;
  for (const int t : o.threads) thread_list.push_back(t > 0 ? t : omp_get_max_threads());
  if (thread_list.empty()) thread_list.push_back(omp_get_max_threads());
  MaterialSpec m;
  m.name = o.material;
  if (o.material == "orthotropic") {
    m.law = OrthotropicParams{};
  } else if (o.material == "suspension") {
    SuspensionParams p;
    p.viscosity = o.viscosity == "tensor" ? ViscosityModel::tensor : ViscosityModel::iiso;
    p.hourglass_model = o.hourglass == "viscous" ? HourglassModel::viscous : HourglassModel::physical;
    p.hourglass = o.hourglass == "viscous" ? 0.1 : 1.0;  // each model's default coefficient
    try {
      const double xi = p.orientation.xi;
      p.orientation = orientation::published_params(orientation::parse_model(o.model));
      p.orientation.xi = xi;
      p.orientation.closure = orientation::parse_closure(o.closure);
    } catch (const std::invalid_argument& e) {
      fmt::print(stderr, "error: bench kernel: {}\n", e.what());
      return 2;
    }
    m.law = p;
  } else {
    fmt::print(stderr, "error: --material {} is not admissible: suspension or orthotropic\n", o.material);
    return 2;
  }
  std::vector<std::string> isas = o.isa;
  if (isas.empty()) isas.push_back("auto");
  std::vector<const kernel::ChunkKernels*> sets;
  try {
    for (const std::string& isa : isas) {
      kernel::select_kernel_isa(isa);
      sets.push_back(&kernel::chunk_kernels());
    }
  } catch (const std::invalid_argument& e) {
    fmt::print(stderr, "error: --isa: {}\n", e.what());
    return 2;
  }
  const std::unique_ptr<Simulation> sim_ptr = make_benchmark_block(o.elements, m);
  Simulation& sim = *sim_ptr;
  // The variants (thread count x kernel set) take turns step by step on one block, so that a
  // slow phase of a shared machine falls on all of them alike and their ratios are steady.
  struct Variant {
    int threads;
    std::size_t set;
  };
  std::vector<Variant> variants;
  for (const int t : thread_list)
    for (std::size_t k = 0; k < isas.size(); ++k) variants.push_back({t, k});
  const auto use = [&](const Variant& v) {
    omp_set_num_threads(v.threads);
    kernel::select_kernel_isa(isas[v.set]);
  };
  for (const Variant& v : variants) {  // warm-up
    use(v);
    sim.advance_steps(1);
  }
  // Each step timed on its own as well: on a shared machine the median step is a steadier
  // figure than the total (which is the official one).
  const std::size_t nv = variants.size();
  std::vector<std::vector<double>> step_seconds(nv);
  std::vector<double> wall(nv, 0.0), cpu(nv, 0.0);
  const auto cpu_now = [] {
    timespec ts{};
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
  };
  for (long st = 0; st < o.steps * static_cast<long>(nv); ++st) {
    const std::size_t s = static_cast<std::size_t>(st) % nv;
    use(variants[s]);
    const double c0 = cpu_now();
    const auto t0 = std::chrono::steady_clock::now();
    sim.advance_steps(1);
    const double ts = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    cpu[s] += cpu_now() - c0;
    wall[s] += ts;
    step_seconds[s].push_back(ts);
  }
  kernel::select_kernel_isa("auto");
  const double ne = static_cast<double>(sim.n_elements());
  const double cycles = ne * static_cast<double>(o.steps);
  for (std::size_t s = 0; s < nv; ++s) {
    const int threads = variants[s].threads;
    const kernel::ChunkKernels& ks = *sets[variants[s].set];
    std::sort(step_seconds[s].begin(), step_seconds[s].end());
    const double median = step_seconds[s].empty() ? 0.0 : step_seconds[s][step_seconds[s].size() / 2];
    const double per_s = cycles / wall[s];
    const double ns = 1e9 * wall[s] * threads / cycles;
    fmt::print(stderr, "{} elements x {} steps on {} threads, {} kernels: {:.3f} s (median step {:.3f} ms)\n",
               sim.n_elements(), o.steps, threads, ks.isa, wall[s], 1e3 * median);
    fmt::print("{{\"element_cycles_per_s\": {:.6g}, \"ns_per_element_cycle_per_core\": {:.4g}, "
               "\"ns_per_element_cycle_per_core_median_step\": {:.4g}, \"cpu_ns_per_element_cycle\": {:.4g}, "
               "\"threads\": {}, \"elements\": {}, \"nodes\": {}, \"steps\": {}, \"material\": \"{}\", "
               "\"viscosity\": \"{}\", \"hourglass\": \"{}\", \"closure\": \"{}\", \"wall_seconds\": {:.4g}, \"cpu_seconds\": {:.4g}, "
               "\"bytes_per_element\": {:.0f}, \"isa\": \"{}\", \"pack_width\": {}}}\n",
               per_s, ns, 1e9 * median * threads / ne, 1e9 * cpu[s] / cycles, threads, sim.n_elements(),
               sim.n_nodes(), o.steps, o.material, o.viscosity, o.hourglass, o.closure, wall[s], cpu[s],
               static_cast<double>(sim.memory_bytes()) / ne, ks.isa, ks.width);
  }
  return 0;
}

}  // namespace lamiflow::app
