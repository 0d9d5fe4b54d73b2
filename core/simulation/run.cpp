/// \file run.cpp
/// The step primitive (Simulation::step, its phases in order) and the run loop.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>

#include <fmt/format.h>
#include <omp.h>

#include "core/element/hex8.hpp"
#include "core/simulation/detail.hpp"
#include "core/simulation.hpp"
#include "core/numeric/interp.hpp"

namespace lamiflow {

using namespace kernel;

double TimeFunction::operator()(double time) const {
  if (t.empty()) return 1.0;
  return interp_linear(t, value, time);
}

void Simulation::refresh_fields() {
  // Re-evaluate the element fields for the current state with a zero step: no orientation
  // change and no forces kept.
  const double dt = m_dt;
  const std::vector<double> A[6] = {m_A[0], m_A[1], m_A[2], m_A[3], m_A[4], m_A[5]};
  const std::vector<double> kap = m_kappa;
  const double orient_elapsed = m_orient_elapsed;
  StepSums s = element_pass(true, true);
  for (int k = 0; k < 6; ++k) m_A[k] = A[k];
  m_kappa = kap;
  m_orient_elapsed = orient_elapsed;
  std::fill(m_fx.begin(), m_fx.end(), 0.0);
  std::fill(m_fy.begin(), m_fy.end(), 0.0);
  std::fill(m_fz.begin(), m_fz.end(), 0.0);
  m_dt = dt;
  m_element_cycles -= static_cast<long>(n_elements());
  (void)s;
}

void Simulation::advance_steps(long n) {
  for (long i = 0; i < n; ++i) step({false, m_step % m_hist_every == 0, false});
}

double Simulation::estimated_end_time() const {
  if (m_spec.time.end_time > 0.0 || !m_spec.press.enabled) return m_spec.time.end_time;
  // Integrate dt = dg / v(g) over the schedule (capacity ignored: an estimate for frames and ETA).
  Press p(m_spec.press);
  double t = 0.0;
  const double span = m_spec.press.initial_gap - m_spec.press.final_gap;
  const int n = 2000;
  for (int i = 0; i < n && !p.closed(); ++i) {
    const double v = std::max(p.speed(0.0, t + 1e-12 + m_spec.press.ramp_time), 1e-300);
    const double dt = span / n / v;
    p.advance(dt, v);
    t += dt;
  }
  return t + m_spec.press.ramp_time / 2.0 + m_spec.press.dwell;
}

void Simulation::prepare_run() {
  if (m_prepared) return;
  m_t_end = estimated_end_time();
  m_press_ends = m_spec.time.end_time <= 0.0 && m_spec.press.enabled;
  const OutputControl& oc = m_spec.output;
  const long est_steps = m_t_end > 0.0 ? std::max(1L, static_cast<long>(std::ceil(m_t_end / m_dt))) : 1L;
  m_hist_every = oc.history_every > 0 ? oc.history_every : std::max(1L, est_steps / 1000);
  m_hist_reserve = static_cast<std::size_t>(est_steps / m_hist_every) + static_cast<std::size_t>(std::max(oc.frames, 0)) + 64;
  m_dt_free = m_dt;
  // Initial velocities (set_node_velocity) carry kinetic energy no force supplied: booked as
  // supplied energy, so that the balance checks the run, not its initial condition.
  m_e_initial = kinetic_energy();
  m_prepared = true;
}

double Simulation::next_step_size(const StepSums& s, bool last) {
  // Growth limited to 10 % a step from the last step the stability allowed (m_dt_free), not
  // from a step shortened to land on the end time or the final gap: after such a landing
  // the run goes on at its stable step (a dwell), and the floor check sees the estimate.
  const TimeControl& tc = m_spec.time;
  const double dt_stable = tc.safety * s.dt_min;
  const double dt_est = tc.dt > 0.0 ? tc.dt : std::min(dt_stable, 1.1 * m_dt_free);
  if (tc.dt <= 0.0 && dt_stable < tc.dt_floor * m_dt_report.used) {
    const auto p = element_centroid(static_cast<std::size_t>(s.dt_elem));
    throw SimulationError(
        fmt::format("step {}, t = {:.6g} s: the stable step {:.3g} s fell below time.dt_floor = {:g} "
                    "of the initial step, limited by element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm "
                    "(excessive distortion or an instability)",
                    m_step, m_time, dt_stable, tc.dt_floor, s.dt_elem, m_spec.mesh.layer[s.dt_elem], p[0], p[1], p[2]),
        m_step, s.dt_elem, m_time, p);
  }
  double dt_new = dt_est;
  m_dt_free = dt_est;
  if (!m_press_ends && !last && m_time + dt_new > m_t_end) dt_new = std::max(m_t_end - m_time, 1e-3 * dt_est);
  if (m_spec.press.enabled) {
    m_press.observe(press_force());
    m_press_speed = m_press.speed(press_force(), m_time);
    const double to_close = m_press.max_step(m_press_speed);  // land exactly on the final gap
    if (to_close < dt_new) dt_new = std::max(to_close, 1e-9 * dt_est);
  }
  if (last) dt_new = m_dt;  // the final pass only evaluates the state
  return dt_new;
}

void Simulation::write_outputs(const StepPlan& plan, StepSums& s, OutputSink* sink) {
  // Outputs describe the state at m_time (positions x^n; velocities of the half step).
  if (plan.history) {
    // KE/IE: kinetic over internal energy (stored + dissipated), the quasi-static check;
    // the stored energies are summed on history steps only, so the progress report shows
    // the last history sample's value.
    const double ie = s.e_stored + m_e_visc + m_e_hg + s.e_hg_stored;
    m_ke_ie_last = ie > 0 ? s.ke / ie : 0.0;
    record_history(s);
    check_energy(s);
    if (sink) sink->on_history(*this);
  }
  if (plan.store && sink) sink->on_frame(*this);
}

void Simulation::advance_clock(double dt_new) {
  m_time += dt_new;
  m_dt = dt_new;
  ++m_step;
  if (m_limit_penalty && m_step % PENALTY_INTERVAL == 0) adapt_penalty();
  if (m_spec.time.mass_scaling == MassScaling::dynamic && m_spec.time.target_dt > 0.0 && m_step % 100 == 0)
    apply_dynamic_mass_scaling();
  if (m_remap.n_columns() > 0 && m_step % m_spec.time.remap_interval == 0) remap_lft();
}

void Simulation::step(const StepPlan& plan, OutputSink* sink) {
  using clock = std::chrono::steady_clock;
  prepare_run();
  const auto te0 = clock::now();
  StepSums s = element_pass(plan.store, plan.history);
  check_elements(s);
  m_element_seconds += std::chrono::duration<double>(clock::now() - te0).count();
  const double dt_new = next_step_size(s, plan.last);
  if (!plan.last) {
    if (!m_rho_in.empty()) {
      // Selective mass: forces to lumped-equivalent ones (a = M^-1 f), before the contact
      // prediction and the node update that use a = f / m.
      double* f[3] = {m_fx.data(), m_fy.data(), m_fz.data()};
      to_lumped_equivalent_forces(m_columns, m_mass, f, m_parallel);
    }
    contact_pass(m_dt, dt_new, plan.history);
    const auto tn0 = clock::now();
    node_pass(m_dt, dt_new, s);
    if (plan.history && !m_rho_in.empty()) {
      const double* v[3] = {m_vx.data(), m_vy.data(), m_vz.data()};
      s.ke += relative_kinetic_energy(m_columns, v);
    }
    advance_tools(dt_new);
    m_node_seconds += std::chrono::duration<double>(clock::now() - tn0).count();
    m_e_visc += s.p_visc * m_dt;
    m_e_hg += s.p_hg * m_dt;
  } else {
    s.ke = kinetic_energy();
    std::fill(m_fx.begin(), m_fx.end(), 0.0);
    std::fill(m_fy.begin(), m_fy.end(), 0.0);
    std::fill(m_fz.begin(), m_fz.end(), 0.0);
  }
  const auto to0 = clock::now();
  write_outputs(plan, s, sink);
  m_output_seconds += std::chrono::duration<double>(clock::now() - to0).count();
  if (!plan.last) advance_clock(dt_new);
}

void Simulation::checkpoint(OutputSink* sink) {
  if (!sink) return;
  const auto t0 = std::chrono::steady_clock::now();
  sink->on_checkpoint(*this);
  m_output_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

RunSummary Simulation::run(OutputSink* sink) {
  using clock = std::chrono::steady_clock;
  const auto t0 = clock::now();
  prepare_run();
  const TimeControl& tc = m_spec.time;
  const OutputControl& oc = m_spec.output;
  const double t_end = m_t_end;
  if (!(t_end > 0.0)) throw std::invalid_argument("time.end_time must be > 0 (or 0 with a [press]: until it has closed)");
  const int n_frames = oc.frames_enabled ? std::max(oc.frames, 0) : -1;
  // Frame k at t = k t_end / n_frames; m_frames counts the frames stored (a restored run
  // goes on with its next frame).
  const auto frame_time = [&](long k) { return n_frames > 0 ? t_end * static_cast<double>(k) / n_frames : (k == 0 ? 0.0 : t_end); };
  auto last_progress = t0;
  if (sink) sink->on_start(*this);
  RunSummary sum;
  const long cycles0 = m_element_cycles;
  const double el0 = m_element_seconds, no0 = m_node_seconds, ou0 = m_output_seconds;
  try {
    for (;;) {
      const bool end = (m_press_ends ? m_press.done() : m_time >= t_end * (1.0 - 1e-12)) || m_step >= tc.max_steps;
      // A stop request (the app's signal handler) makes this step the last pass.
      const bool stop = !end && m_stop != nullptr && m_stop->load(std::memory_order_relaxed);
      const bool last = end || stop;
      if (stop) {
        sum.interrupted = true;
        // The state where the run stopped, before the last pass changes it (that pass
        // evaluates the state for its frame: orientation, press observation): a restart goes
        // on from exactly here.
        checkpoint(sink);
      }
      const bool frame_due = n_frames >= 0 && (m_time >= frame_time(m_frames) * (1.0 - 1e-12) || (last && m_frames <= std::max(n_frames, 1)));
      const bool hist_due = m_step % m_hist_every == 0 || last || frame_due;
      step({frame_due, hist_due, last}, sink);
      if (frame_due) ++m_frames;
      // A checkpoint after every frame but the last: the state between this step and the next.
      if (frame_due && !last) checkpoint(sink);
      if (oc.progress_seconds > 0.0 && m_progress) {
        const auto now = clock::now();
        if (std::chrono::duration<double>(now - last_progress).count() >= oc.progress_seconds || last) {
          const auto tp0 = now;
          last_progress = now;
          const double wall = std::chrono::duration<double>(now - t0).count();
          Progress pr;
          pr.step = m_step;
          pr.time = m_time;
          pr.fraction = std::min(1.0, m_time / t_end);
          pr.dt = m_dt;
          pr.ke_ie = m_ke_ie_last;
          pr.eta_seconds = pr.fraction > 0 ? wall * (1.0 - pr.fraction) / pr.fraction : 0.0;
          if (m_spec.press.enabled) {
            pr.has_press = true;
            pr.gap = m_press.gap();
            pr.force = press_force();
          }
          for (std::size_t b = 0; b < m_spec.bcs.size() && !pr.has_press; ++b)
            if (m_spec.bcs[b].press) {
              pr.has_press = true;
              pr.gap = gap_of(b);
              pr.force = (m_spec.bcs[b].value >= 0 ? 1.0 : -1.0) * m_bc_reaction[b];
            }
          m_progress(pr);
          m_output_seconds += std::chrono::duration<double>(clock::now() - tp0).count();
        }
      }
      if (last) break;
    }
  } catch (const SimulationError& err) {
    if (sink) sink->on_failure(*this, err);
    throw;
  }
  sum.steps = m_step;
  sum.time = m_time;
  sum.wall_seconds = std::chrono::duration<double>(clock::now() - t0).count();
  sum.element_seconds = m_element_seconds - el0;
  sum.node_seconds = m_node_seconds - no0;
  sum.output_seconds = m_output_seconds - ou0;
  const auto& h = m_history;
  sum.added_mass_ratio = h.at("added_mass_ratio").back();
  if (const auto it = h.find("selective_mass_ratio"); it != h.end()) sum.selective_mass_ratio = it->second.back();
  const double w = std::abs(h.at("external_work").back());
  sum.energy_balance_error = std::abs(h.at("energy_error").back()) / std::max(w, 1e-300);
  sum.max_volume_error = m_max_volume_error;
  sum.max_volume_error_lft = m_max_volume_error_lft;
  sum.min_corner_jacobian = std::min(1.0, m_quality.min_sj);
  sum.min_corner_jacobian_element = m_quality.element;
  sum.min_corner_jacobian_time = m_quality.time;
  sum.min_corner_jacobian_position = m_quality.position;
  sum.first_poor_element = m_quality.first_poor_element;
  sum.first_poor_position = m_quality.first_poor_position;
  sum.poor_elements_max = m_quality.n_poor_max;
  sum.inverted_elements_max = m_quality.n_inverted_max;
  sum.poor_elements_behind_front_max = m_quality.n_poor_behind_max;
  sum.inverted_elements_behind_front_max = m_quality.n_inverted_behind_max;
  sum.first_poor_time = m_quality.first_poor_time;
  sum.press_stalled = m_spec.press.enabled && m_press.stalled();
  sum.gap_reached = m_spec.press.enabled ? m_press.gap() : 0.0;
  sum.element_cycles_per_second = static_cast<double>(m_element_cycles - cycles0) / std::max(sum.wall_seconds, 1e-9);
  sum.contact_seconds = m_contact_seconds;
  const QuasiStatic q = quasi_static(h);
  sum.ke_ie_final = q.ke_ie_final;
  sum.ke_ie_max_late = q.ke_ie_max_late;
  sum.quasi_static_gap = q.gap;
  sum.ke_w_max_late = q.ke_w_max_late;
  sum.hg_ie_final = q.hg_ie_final;
  sum.hg_ie_max = q.hg_ie_max;
  sum.hg_woven_ie_final = q.hg_woven_ie_final;
  sum.hg_woven_ie_max = q.hg_woven_ie_max;
  sum.remaps = m_remaps;
  sum.remaps_with_undo = m_remaps_with_undo;
  sum.remap_columns_undone = m_remap_undone;
  if (sink) sink->on_finish(*this, sum);
  return sum;
}

std::size_t Simulation::memory_bytes() const {
  std::size_t b = 0;
  const auto add = [&b](const auto& v) { b += v.capacity() * sizeof(v[0]); };
  for (const auto* v : {&m_x, &m_y, &m_z, &m_vx, &m_vy, &m_vz, &m_fx, &m_fy, &m_fz, &m_mass, &m_inv_mass,
                        &m_V0, &m_rho, &m_rho_phys, &m_kappa, &m_dte, &m_p, &m_jac, &m_eta, &m_bc_reaction,
                        &m_tool_offset, &m_tool_velocity, &m_tool_force, &m_contact_force})
    add(*v);
  for (const auto& v : m_A) add(v);
  for (const auto& v : m_J0inv) add(v);
  for (const auto& v : m_c0) add(v);
  for (const auto& v : m_khg) add(v);
  for (const auto& v : m_sig) add(v);
  add(m_conn);
  add(m_dof_bc);
  add(m_surface_nodes);
  add(m_boundary_faces);
  add(m_stiffness);
  add(m_chunks);
  for (const auto& c : m_colors) add(c);
  for (const auto& n : m_bc_nodes) add(n);
  // The model kept with the solver: the mesh (reference coordinates, connectivity, layers,
  // node sets) and the per-element material index.
  const Mesh& mesh = m_spec.mesh;
  add(mesh.x);
  add(mesh.y);
  add(mesh.z);
  add(mesh.hex);
  add(mesh.layer);
  for (const auto& [name, ids] : mesh.node_sets) add(ids);
  add(m_spec.element_material);
  return b;
}

}  // namespace lamiflow
