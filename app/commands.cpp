#include "app/commands.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <limits>
#include <omp.h>

#include "app/case_file.hpp"
#include "app/model_builder.hpp"
#include "app/stability.hpp"
#include "core/case.hpp"
#include "core/benchmark_block.hpp"
#include "core/element/chunk_kernels.hpp"
#include "core/simulation.hpp"
#include "core/element/hex8.hpp"
#include "core/time/accuracy.hpp"
#include "geometry/tray.hpp"
#include "reports/html_report.hpp"
#include "reports/results_file.hpp"
#include "reports/vtk_export.hpp"

namespace lamiflow::app {
namespace fs = std::filesystem;

namespace {

/// Triangulation of tool k for the results file: mesh tools as given; planes and disks as a
/// square or a disk patch around the charge (1.5 times its plan extent), in the tool frame.
void tool_triangulation(const Simulation& s, std::size_t k, std::vector<double>& v, std::vector<std::int64_t>& t) {
  const ToolSpec& ts = s.tool(k).spec();
  if (ts.shape == ToolShape::mesh) {
    for (const auto& p : ts.surface.vertices) v.insert(v.end(), p.begin(), p.end());
    for (const auto& tr : ts.surface.triangles) t.insert(t.end(), tr.begin(), tr.end());
    return;
  }
  const double nn = std::sqrt(ts.normal[0] * ts.normal[0] + ts.normal[1] * ts.normal[1] + ts.normal[2] * ts.normal[2]);
  const double n[3] = {ts.normal[0] / nn, ts.normal[1] / nn, ts.normal[2] / nn};
  // In-plane axes e1, e2 with e1 x e2 = n (counter-clockwise seen from the charge).
  double e1[3] = {1, 0, 0};
  if (std::abs(n[0]) > 0.9) e1[0] = 0, e1[1] = 1;
  const double dp = e1[0] * n[0] + e1[1] * n[1] + e1[2] * n[2];
  for (int d = 0; d < 3; ++d) e1[d] -= dp * n[d];
  const double l1 = std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  for (double& c : e1) c /= l1;
  const double e2[3] = {n[1] * e1[2] - n[2] * e1[1], n[2] * e1[0] - n[0] * e1[2], n[0] * e1[1] - n[1] * e1[0]};
  double extent = ts.radius;
  if (ts.shape == ToolShape::plane) {
    double r = 0.0;
    for (std::size_t i = 0; i < s.n_nodes(); ++i)
      r = std::max(r, std::hypot(s.x()[i] - ts.point[0], s.y()[i] - ts.point[1], s.z()[i] - ts.point[2]));
    extent = 1.5 * r;
  }
  const int seg = 48;
  v.insert(v.end(), ts.point.begin(), ts.point.end());
  for (int i = 0; i < seg; ++i) {
    const double a = 2 * M_PI * i / seg;
    const double r = ts.shape == ToolShape::disk ? extent : extent / std::max(std::abs(std::cos(a)), std::abs(std::sin(a)));
    for (int d = 0; d < 3; ++d) v.push_back(ts.point[d] + r * (std::cos(a) * e1[d] + std::sin(a) * e2[d]));
  }
  for (int i = 0; i < seg; ++i) t.insert(t.end(), {0, 1 + i, 1 + (i + 1) % seg});
}

/// Writes results.h5 as the run goes: mesh at the start, frames when due, the history with
/// every frame and every 200 samples, and /failure when the run stops on an error.
class H5Sink final : public OutputSink {
 public:
  H5Sink(const std::string& path, std::string resolved) : m_w(path), m_resolved(std::move(resolved)) {}

  void on_start(const Simulation& s) override {
    const Mesh& m = s.mesh();
    std::vector<double> nodes(3 * m.n_nodes());
    for (std::size_t i = 0; i < m.n_nodes(); ++i) {
      nodes[3 * i] = m.x[i];
      nodes[3 * i + 1] = m.y[i];
      nodes[3 * i + 2] = m.z[i];
    }
    std::vector<std::int64_t> hex(m.hex.begin(), m.hex.end());
    std::vector<std::int32_t> mat(m.n_elements());
    for (std::size_t e = 0; e < m.n_elements(); ++e) mat[e] = s.element_material(e);
    reports::MeshView mv{nodes, hex, mat, m.layer, {}};
    for (const auto& ms : s.spec().materials) mv.material_names.push_back(ms.name);
    m_w.write_mesh(mv);
    m_w.write_attribute("title", s.spec().title);
    m_w.write_attribute("resolved_case", m_resolved);
    for (std::size_t k = 0; k < s.n_tools(); ++k) {
      std::vector<double> v;
      std::vector<std::int64_t> t;
      tool_triangulation(s, k, v, t);
      m_w.write_tool(s.tool(k).spec().name, v, t, s.tool(k).spec().moving);
    }
  }
  void on_frame(const Simulation& s) override {
    const std::size_t nn = s.n_nodes(), ne = s.n_elements();
    m_pos.resize(3 * nn);
    m_vel.resize(3 * nn);
    for (std::size_t i = 0; i < nn; ++i) {
      m_pos[3 * i] = s.x()[i];
      m_pos[3 * i + 1] = s.y()[i];
      m_pos[3 * i + 2] = s.z()[i];
      m_vel[3 * i] = s.vx()[i];
      m_vel[3 * i + 1] = s.vy()[i];
      m_vel[3 * i + 2] = s.vz()[i];
    }
    m_ori.resize(6 * ne);
    m_sig.resize(6 * ne);
    for (std::size_t e = 0; e < ne; ++e)
      for (int k = 0; k < 6; ++k) {
        m_ori[6 * e + k] = s.orientation(k)[e];
        m_sig[6 * e + k] = s.stress(k)[e];
      }
    reports::FrameView f;
    f.time = s.time();
    f.positions = m_pos;
    f.velocities = m_vel;
    f.orientation = m_ori;
    f.stress = m_sig;
    f.pressure = s.pressure();
    f.jacobian = s.jacobian();
    f.viscosity = s.viscosity();
    if (s.n_tools() > 0) {
      m_cp = s.contact_pressure();
      f.extra["contact_pressure"] = {std::span<const double>(m_cp), 1};
      m_offsets.clear();
      for (std::size_t k = 0; k < s.n_tools(); ++k)
        for (double c : s.tool_offset(k)) m_offsets.push_back(c);
      f.extra["tool_offsets"] = {std::span<const double>(m_offsets), 3};
    }
    m_w.write_frame(f);
    m_w.write_history(s.history());
  }
  void on_history(const Simulation& s) override {
    if (++m_samples % 200 == 0) m_w.write_history(s.history());
  }
  void on_failure(const Simulation& s, const SimulationError& e) override {
    m_w.write_history(s.history());
    reports::FailureInfo fi;
    fi.message = e.what();
    fi.step = e.step;
    fi.element = e.element;
    fi.time = e.time;
    for (int k = 0; k < 3; ++k) fi.position[k] = e.position[k];
    m_w.write_failure(fi);
    m_w.write_attribute("steps", std::to_string(s.step()));
    m_w.write_attribute("wall_seconds", "-");
  }
  void on_finish(const Simulation& s, const RunSummary& r) override {
    m_w.write_history(s.history());
    m_w.write_attribute("steps", std::to_string(r.steps));
    m_w.write_attribute("wall_seconds", fmt::format("{:.3f}", r.wall_seconds));
  }

 private:
  reports::ResultsWriter m_w;
  std::string m_resolved;
  std::vector<double> m_pos, m_vel, m_ori, m_sig, m_cp, m_offsets;
  long m_samples = 0;
};

void print_model(const Simulation& sim, const std::string& case_file) {
  const StableStepReport& r = sim.stable_step_report();
  fmt::print(stderr,
             "{}: {} elements, {} nodes, {} materials\n"
             "  stable step (physical density): wave {:.3e} s, viscous {:.3e} s, combined {:.3e} s "
             "(element {})\n  step used: {:.3e} s\n  element kernels: {} ({} elements per pack)\n",
             case_file, sim.n_elements(), sim.n_nodes(), sim.spec().materials.size(), r.wave, r.viscous,
             r.combined, r.limiting_element, r.used, kernel::chunk_kernels().isa, kernel::chunk_kernels().width);
}

}  // namespace

int run_case(const RunOptions& o) {
  Case c;
  ModelSpec spec;
  try {
    c = read_case(o.case_file, o.sets);
    spec = make_model(c);
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
  const std::string dir = o.output_dir.empty() ? (fs::path("results") / fs::path(o.case_file).stem()).string() : o.output_dir;
  fs::create_directories(dir);
  const std::string resolved = resolved_toml(c);
  {
    std::ofstream(fs::path(dir) / "resolved.toml") << resolved;
  }
  if (o.quiet) spec.output.progress_seconds = 0.0;
  std::unique_ptr<Simulation> sim;
  try {
    sim = std::make_unique<Simulation>(std::move(spec));
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}: {}\n", o.case_file, e.what());
    return 2;
  }
  if (!o.quiet) print_model(*sim, o.case_file);
  sim->set_progress([](const Progress& p) {
    const std::string press = p.has_press ? fmt::format("  gap {:.4g} mm  force {:.4g} N", p.gap, p.force) : "";
    fmt::print(stderr, "step {:>9}  t {:.5g} s ({:5.1f} %)  dt {:.3g} s{}  KE/IE {:.2e}  ETA {:.0f} s\n", p.step, p.time,
               100.0 * p.fraction, p.dt, press, p.ke_ie, p.eta_seconds);
  });
  H5Sink sink((fs::path(dir) / "results.h5").string(), resolved);
  int rc = 0;
  RunSummary s;
  try {
    s = sim->run(&sink);
  } catch (const SimulationError& e) {
    fmt::print(stderr, "error: {}\n  results.h5 keeps the frames written before the failure and /failure\n", e.what());
    rc = 3;
  }
  if (rc == 0) {
    // Quasi-static check: a mass-scaled run whose kinetic energy is a sizeable share of the work
    // answers for the scaled density, not the material (README "Stability stress tests").
    const double ke_ratio = s.ke_w_max_late;
    if (ke_ratio > QUASI_STATIC_KE_RATIO)
      fmt::print(stderr,
                 "warning: the run is inertia-dominated: kinetic energy / external work = {:.3g} in its second half "
                 "(> {:g}); forces and flow include inertia of the mass-scaled density (added mass {:.3g}): "
                 "lower time.target_dt or the press speed\n",
                 ke_ratio, QUASI_STATIC_KE_RATIO, s.added_mass_ratio);
    const auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : std::string("null"); };
    std::ofstream(fs::path(dir) / "summary.json")
        << fmt::format("{{\"steps\": {}, \"time\": {:.9g}, \"wall_seconds\": {:.6g}, \"added_mass_ratio\": {:.6g}, "
                       "\"energy_balance_error\": {:.6g}, \"max_volume_error\": {:.6g}, \"element_cycles_per_s\": {:.6g}, "
                       "\"contact_seconds\": {:.6g}, \"element_seconds\": {:.6g}, \"node_seconds\": {:.6g}, "
                       "\"output_seconds\": {:.6g}, \"kinetic_ratio\": {:.6g}, \"ke_ie_final\": {}, \"ke_ie_max_late\": {}, "
                       "\"quasi_static_gap\": {}, \"selective_mass_ratio\": {:.6g}, \"kernel_isa\": \"{}\", "
                       "\"min_corner_jacobian\": {:.6g}, \"min_corner_jacobian_element\": {}, \"min_corner_jacobian_time\": {:.6g}, "
                       "\"poor_elements_max\": {}, \"inverted_elements_max\": {}, \"min_corner_jacobian_limit\": {:.6g}, "
                       "\"hourglass_ratio_final\": {:.6g}, \"hourglass_ratio_max\": {:.6g}, \"press_stalled\": {}, \"gap_reached\": {:.6g}}}\n",
                       s.steps, s.time, s.wall_seconds, s.added_mass_ratio, s.energy_balance_error,
                       s.max_volume_error, s.element_cycles_per_second, s.contact_seconds, s.element_seconds,
                       s.node_seconds, s.output_seconds, ke_ratio, num(s.ke_ie_final), num(s.ke_ie_max_late),
                       num(s.quasi_static_gap), s.selective_mass_ratio, kernel::chunk_kernels().isa,
                       s.min_corner_jacobian, s.min_corner_jacobian_element, s.min_corner_jacobian_time, s.poor_elements_max,
                       s.inverted_elements_max, sim->spec().time.min_corner_jacobian, s.hg_ie_final, s.hg_ie_max,
                       s.press_stalled ? "true" : "false", s.gap_reached);
    if (s.press_stalled)
      fmt::print(stderr,
                 "warning: the press stalled at its capacity press.capacity = {:.4g} N at a gap of {:.4g} mm, short of the "
                 "final gap {:.4g} mm: the part cannot be closed there with this charge and press\n",
                 sim->spec().press.capacity, s.gap_reached, sim->spec().press.final_gap);
    if (s.poor_elements_max > 0)
      fmt::print(stderr,
                 "warning: element quality: up to {} elements had a corner scaled Jacobian below time.min_corner_jacobian = {:g} "
                 "({} with an inverted corner); the worst, {:.3g}, element {} at t = {:.4g} s: the formed part is not sound\n",
                 s.poor_elements_max, sim->spec().time.min_corner_jacobian, s.inverted_elements_max, s.min_corner_jacobian,
                 s.min_corner_jacobian_element, s.min_corner_jacobian_time);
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
  if (o.report) {
    try {
      const reports::ReportSummary r = reports::write_report(dir);
      if (!o.quiet) {
        if (!r.images_note.empty()) fmt::print(stderr, "note: no images: {}\n", r.images_note);
        fmt::print(stderr, "report: {} ({}; {} images, {} VTK frames, {:.2f} s)\n", r.index_html,
                   r.feasible ? "feasible" : "not feasible", r.images, r.vtk_frames, r.seconds);
      }
    } catch (const std::exception& e) {
      fmt::print(stderr, "warning: report not written: {}\n", e.what());
    }
  }
  if (!o.quiet) fmt::print(stderr, "results: {}\n", (fs::path(dir) / "results.h5").string());
  return rc;
}

int check_case(const std::string& case_file, const std::vector<std::string>& sets) {
  try {
    Case c = read_case(case_file, sets);
    Simulation sim(make_model(c));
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
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
}

int geometry_case(const std::string& case_file, const std::string& output_dir, const std::vector<std::string>& sets) {
  try {
    const Case c = read_case(case_file, sets);
    const auto t0 = std::chrono::steady_clock::now();
    const ModelSpec spec = make_model(c);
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
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
}

int bench_squeeze(const SqueezeBenchOptions& o, const std::string& scene) {
  if (o.threads > 0) omp_set_num_threads(o.threads);
  constexpr double ETA_STAR = 0.094 + (4.7 - 3 * 0.094) / 12.0, R0 = 20.0, H0 = 4.0, V = 1.0;
  // Meshes: core = ring = 2n, layers = n (--meshes), or the cross product --inplane x --layers.
  std::vector<std::pair<int, int>> meshes;
  if (!o.inplane.empty() || !o.layers.empty()) {
    for (int c : o.inplane.empty() ? std::vector<int>{4} : o.inplane)
      for (int l : o.layers.empty() ? std::vector<int>{2} : o.layers) meshes.emplace_back(c, l);
  } else {
    for (int n : o.meshes) meshes.emplace_back(2 * n, n);
  }
  // Mass scaling: the targets, or the accuracy presets (time.target_dt = 0, time.accuracy).
  std::vector<std::string> targets;
  if (!o.accuracy.empty()) {
    for (const auto& a : o.accuracy) targets.push_back(a);
  } else {
    for (double dt : o.target_dt) targets.push_back(fmt::format("{:g}", dt));
  }
  std::string extra;
  for (const auto& x : o.sets) extra += (extra.empty() ? "" : ", ") + x;
  if (!extra.empty()) fmt::print("Overrides in every row: {}\n\n", extra);
  fmt::print("| mesh (core x ring x layers) | elements | target dt (s) | added mass | steps | wall (s) | "
             "max force error | force error at h = 2 mm | V10 inertia term at h = 2 mm |\n|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& [core, layers] : meshes) {
    for (const std::string& target : targets) {
      const bool preset = !o.accuracy.empty();
      std::vector<std::string> sets = {
          "materials.lft.kappa=1e3", fmt::format("mesh.cylinder.core_divisions={}", core),
          fmt::format("mesh.cylinder.ring_divisions={}", core), fmt::format("layers[0].divisions={}", layers),
          preset ? std::string("time.target_dt=0") : "time.target_dt=" + target, "output.progress_seconds=0",
          "output.write_frames=false"};
      if (preset) sets.push_back("time.accuracy=\"" + target + "\"");
      sets.insert(sets.end(), o.sets.begin(), o.sets.end());
      Simulation sim(make_model(read_case(scene, sets)));
      // Meshed (polygonal) area: the reference volume over h0.
      double vol = 0.0;
      const Mesh& m = sim.mesh();
      for (std::size_t e = 0; e < m.n_elements(); ++e) {
        double x[8], y[8], z[8];
        for (int a = 0; a < 8; ++a) {
          x[a] = m.x[m.hex[8 * e + a]];
          y[a] = m.y[m.hex[8 * e + a]];
          z[a] = m.z[m.hex[8 * e + a]];
        }
        vol += 8.0 * det(hex8::parametric_gradient(x, y, z));
      }
      const double area = vol / H0;
      const double target_dt = sim.spec().time.target_dt;
      const RunSummary r = sim.run(nullptr);
      const auto& h = sim.history();
      double max_err = 0.0, end_err = 0.0;
      for (std::size_t i = 0; i < h.at("time").size(); ++i) {
        if (h.at("time")[i] < 0.2) continue;
        const double gap = h.at("gap")[i];
        const double f_exact = 3.0 * ETA_STAR * V / gap * area * H0 / gap;
        const double err = std::abs(h.at("press_force")[i] / f_exact - 1.0);
        max_err = std::max(max_err, err);
        end_err = err;
      }
      const double rho = 1.455e-9 * (1.0 + h.at("added_mass_ratio").back());
      const double inertia = rho * (V / 2.0) * R0 * R0 * 2.0 / (16.0 * ETA_STAR);
      fmt::print("| {}x{}x{} | {} | {}{:.2e} | {:.3g} | {} | {:.2f} | {:.2e} | {:.2e} | {:.2e} |\n", core, core, layers,
                 sim.n_elements(), preset ? target + " " : "", target_dt, h.at("added_mass_ratio").back(), r.steps,
                 r.wall_seconds, max_err, end_err, inertia);
      std::fflush(stdout);
    }
  }
  return 0;
}

int report_run(const std::string& run_dir, const reports::ReportOptions& options) {
  try {
    const reports::ReportSummary r = reports::write_report(run_dir, options);
    if (!r.images_note.empty() && options.images) fmt::print(stderr, "warning: no images: {}\n", r.images_note);
    fmt::print(stderr, "report: {} ({}; {} images, {} VTK frames in {:.2f} s: read {:.2f}, metrics {:.2f}, VTK {:.2f}, images {:.2f})\n",
               r.index_html, r.feasible ? "feasible" : "not feasible", r.images, r.vtk_frames, r.seconds, r.read_seconds,
               r.metrics_seconds, r.vtk_seconds, r.image_seconds);
    return 0;
  } catch (const std::exception& e) {
    fmt::print(stderr, "error: {}\n", e.what());
    return 2;
  }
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
    p.orientation.closure = orientation::parse_closure(o.closure);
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
               "\"viscosity\": \"{}\", \"closure\": \"{}\", \"wall_seconds\": {:.4g}, \"cpu_seconds\": {:.4g}, "
               "\"bytes_per_element\": {:.0f}, \"isa\": \"{}\", \"pack_width\": {}}}\n",
               per_s, ns, 1e9 * median * threads / ne, 1e9 * cpu[s] / cycles, threads, sim.n_elements(),
               sim.n_nodes(), o.steps, o.material, o.viscosity, o.closure, wall[s], cpu[s],
               static_cast<double>(sim.memory_bytes()) / ne, ks.isa, ks.width);
  }
  return 0;
}

}  // namespace lamiflow::app
