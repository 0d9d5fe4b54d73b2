#include "reports/results_sink.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

namespace lamiflow::reports {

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

ResultsSink::ResultsSink(const std::string& path, std::string resolved) : m_w(path), m_resolved(std::move(resolved)) {}

ResultsSink::ResultsSink(const std::string& path, std::string resolved, const RestartMark& from, std::string restarts)
    : m_w(path, from), m_resolved(std::move(resolved)), m_from(from), m_restarts(std::move(restarts)) {}

void ResultsSink::on_start(const Simulation& s) {
  m_w.write_status(k_status_running);
  if (m_from.slot >= 0) {
    // A continued run: mesh, tools and case are in the file; the restarts are listed.
    m_restarts += fmt::format("{}step {} (t = {:.9g} s, frame {})", m_restarts.empty() ? "" : "; ", s.step(), s.time(),
                              m_from.frames);
    m_w.write_attribute("restarts", m_restarts);
    return;
  }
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
  MeshView mv{nodes, hex, mat, m.layer, {}};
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

void ResultsSink::on_frame(const Simulation& s) {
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
  FrameView f;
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

void ResultsSink::on_history(const Simulation& s) {
  if (++m_samples % 200 == 0) m_w.write_history(s.history());
  fault_point("history");
}

void ResultsSink::on_checkpoint(const Simulation& s) {
  if (s.frames_stored() != m_w.frames_written())
    throw std::logic_error("restart state: the run stored " + std::to_string(s.frames_stored()) + " frames, " +
                           std::to_string(m_w.frames_written()) + " are in the file");
  m_w.write_history(s.history());  // in the file before the mark that counts its samples
  const auto it = s.history().find("time");
  RestartMark at;
  at.frames = s.frames_stored();
  at.history_samples = it == s.history().end() ? 0 : static_cast<std::int64_t>(it->second.size());
  at.step = s.step();
  m_w.write_restart(s.state(), at);
}

void ResultsSink::on_failure(const Simulation& s, const SimulationError& e) {
  m_w.write_history(s.history());
  FailureInfo fi;
  fi.message = e.what();
  fi.step = e.step;
  fi.element = e.element;
  fi.time = e.time;
  for (int k = 0; k < 3; ++k) fi.position[k] = e.position[k];
  m_w.write_failure(fi);
  m_w.write_attribute("steps", std::to_string(s.step()));
  m_w.write_attribute("wall_seconds", "-");
  m_w.write_status(k_status_failed, fi.message);
}

bool ResultsSink::on_io_failure(const Simulation& s, const std::string& message) noexcept {
  if (m_w.broken()) return false;
  try {
    FailureInfo fi;
    fi.message = message;
    fi.kind = "io";
    fi.step = s.step();
    fi.time = s.time();
    m_w.write_status(k_status_failed, message);
    m_w.write_failure(fi);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

void ResultsSink::on_finish(const Simulation& s, const RunSummary& r) {
  m_w.write_history(s.history());
  m_w.write_attribute("steps", std::to_string(r.steps));
  m_w.write_attribute("wall_seconds", fmt::format("{:.3f}", r.wall_seconds));
  if (r.interrupted)
    m_w.write_status(k_status_interrupted,
                     fmt::format("stopped on request (SIGINT or SIGTERM) at step {}, t = {:.6g} s", r.steps, r.time));
  else
    m_w.write_status(k_status_completed);
}

void write_summary_json(const std::string& path, const RunSummary& s, const std::string& kernel_isa,
                        double min_corner_jacobian_limit) {
  const auto num = [](double v) { return std::isfinite(v) ? fmt::format("{:.6g}", v) : std::string("null"); };
  const auto vec = [&](const std::array<double, 3>& v) { return fmt::format("[{}, {}, {}]", num(v[0]), num(v[1]), num(v[2])); };
  write_file_atomic(path,
      fmt::format("{{\"status\": \"{}\", \"steps\": {}, \"time\": {:.9g}, \"wall_seconds\": {:.6g}, \"added_mass_ratio\": {:.6g}, "
                     "\"energy_balance_error\": {:.6g}, \"max_volume_error\": {:.6g}, \"element_cycles_per_s\": {:.6g}, "
                     "\"contact_seconds\": {:.6g}, \"element_seconds\": {:.6g}, \"node_seconds\": {:.6g}, "
                     "\"output_seconds\": {:.6g}, \"kinetic_ratio\": {:.6g}, \"ke_ie_final\": {}, \"ke_ie_max_late\": {}, "
                     "\"quasi_static_gap\": {}, \"selective_mass_ratio\": {:.6g}, \"kernel_isa\": \"{}\", "
                     "\"min_corner_jacobian\": {:.6g}, \"min_corner_jacobian_element\": {}, \"min_corner_jacobian_time\": {:.6g}, "
                     "\"poor_elements_max\": {}, \"inverted_elements_max\": {}, \"min_corner_jacobian_limit\": {:.6g}, "
                     "\"hourglass_ratio_final\": {:.6g}, \"hourglass_ratio_max\": {:.6g}, \"press_stalled\": {}, "
                     "\"gap_reached\": {:.6g}, \"max_volume_error_lft\": {:.6g}, \"first_poor_time\": {}, "
                     "\"min_corner_jacobian_position\": {}, \"first_poor_element\": {}, \"first_poor_position\": {}, "
                     "\"hourglass_ratio_woven_final\": {:.6g}, \"hourglass_ratio_woven_max\": {:.6g}, "
                     "\"poor_elements_behind_front_max\": {}, \"inverted_elements_behind_front_max\": {}, "
                     "\"remaps\": {}, \"remaps_with_undo\": {}, \"remap_columns_undone\": {}}}\n",
                     s.interrupted ? k_status_interrupted : k_status_completed, s.steps, s.time, s.wall_seconds, s.added_mass_ratio, s.energy_balance_error,
                     s.max_volume_error, s.element_cycles_per_second, s.contact_seconds, s.element_seconds,
                     s.node_seconds, s.output_seconds, s.ke_w_max_late, num(s.ke_ie_final), num(s.ke_ie_max_late),
                     num(s.quasi_static_gap), s.selective_mass_ratio, kernel_isa, s.min_corner_jacobian,
                     s.min_corner_jacobian_element, s.min_corner_jacobian_time, s.poor_elements_max, s.inverted_elements_max,
                     min_corner_jacobian_limit, s.hg_ie_final, s.hg_ie_max, s.press_stalled ? "true" : "false", s.gap_reached,
                     s.max_volume_error_lft, s.first_poor_time >= 0.0 ? fmt::format("{:.6g}", s.first_poor_time) : "null",
                     vec(s.min_corner_jacobian_position), s.first_poor_element,
                     s.first_poor_time >= 0.0 ? vec(s.first_poor_position) : std::string("null"), s.hg_woven_ie_final,
                     s.hg_woven_ie_max, s.poor_elements_behind_front_max, s.inverted_elements_behind_front_max,
                     s.remaps, s.remaps_with_undo, s.remap_columns_undone));
}

}  // namespace lamiflow::reports
