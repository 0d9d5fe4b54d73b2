/// \file state.cpp
/// The run's state between two steps (Simulation::state, Simulation::restore): what a restart
/// saves at its checkpoints (OutputSink::on_checkpoint) and loads into a Simulation built anew
/// from the same model, so that the restarted run goes on bit for bit.
///
/// Every member of Simulation, saved (S) or not, and why not:
///   m_spec                                  rebuilt: the model (the constructor normalises
///                                           press.direction and initial_gap the same way)
///   m_x m_y m_z m_vx m_vy m_vz              S  positions x^n, velocities v^(n-1/2)
///   m_fx m_fy m_fz                          not saved: zero between steps (node_pass clears
///                                           every DOF, the last pass too); restore clears them
///   m_mass                                  S  lumped (or translational) masses: dynamic mass
///                                           scaling adds to them
///   m_inv_mass                              rebuilt: 1 / m_mass, the same division
///   m_conn m_rho_phys m_J0inv m_c0 m_khg m_stiffness m_wave_modulus
///                                           rebuilt: reference configuration and materials
///   m_V0                                    rebuilt; S with the column remap on (material moves)
///   m_e_remap m_remaps m_remap_courant m_remap_tilt m_remap_boundary m_remaps_with_undo m_remap_undone
///                                           S  with the column remap on: its energy and figures
///   m_remap m_remap_dV0 m_remap_dx m_surface_index
///                                           rebuilt: the remap's plan and scratch
///   m_rho                                   S  scaled density (dynamic mass scaling)
///   m_rho_in m_mass_full m_mass_trans       S  selective mass scaling (dynamic: they grow)
///   m_columns                               rebuilt: the columns from the mesh and BCs; their
///                                           masses b, g, 1/Q from m_mass_trans, m_mass_full
///                                           (update_column_masses, as after each rescaling)
///   m_A                                     S  fibre orientation per element
///   m_kappa                                 S  penalty modulus (kappa_mode adaptive, limit)
///   m_dte                                   S  stable step per element of the last pass (read
///                                           by the dynamic mass scaling; adapt_penalty
///                                           zeroes entries between passes)
///   m_sig m_p m_jac m_eta                   not saved: element outputs, written by the element
///                                           pass of each frame before they are read
///   m_chunks m_colors m_bc_nodes m_dof_bc   rebuilt: execution plan and boundary conditions
///   m_time m_dt m_step                      S  clock (m_dt: the step of the last advance)
///   m_orient_elapsed                        S  time since the last update of A
///   m_w_ext m_e_visc m_e_hg m_w_int         S  energy accumulators
///   m_mass_phys                             rebuilt: physical mass
///   m_e_initial                             S  kinetic energy of the initial velocities (set
///                                           at the first step of the run)
///   m_e_kappa m_e_mass                      S  energy booked by penalty and mass scaling
///   m_max_volume_error(_lft) m_quality      S  trackers behind the summary
///   m_bc_reaction                           S  reactions of the last step (progress, gap)
///   m_tools m_surface_nodes m_boundary_faces m_contact_band m_ct_col_start m_ct_col_surf
///   m_ct_cols                               rebuilt: tool geometry and contact topology
///   m_tool_offset                           S  rigid displacement of each tool
///   m_tool_force                            S  the press force of the last step: the next
///                                           step's press observation reads it first
///   m_tool_velocity                         not saved: set from m_press_speed at the start of
///                                           each contact pass
///   m_contact_force                         not saved: cleared for every surface node in each
///                                           contact pass before it is summed (frames read it
///                                           after a pass)
///   m_contact_margin m_contact_tri          S  search caches: which nodes are searched this
///                                           step, and the triangle each search starts from
///   m_ct_alpha m_ct_kind m_ct_n             not saved: column contact scratch, written for
///                                           every coupled surface node in each contact pass
///                                           before the column solve reads it
///   m_max_penetration                       S  at the last measured step (history)
///   m_contact_seconds m_element_seconds m_node_seconds m_output_seconds m_element_cycles
///                                           not saved: wall-time figures of this process
///   m_press                                 S  gap, travel, dwell left, capacity factor, stall
///                                           time, closed, stalled (PressState)
///   m_press_speed                           S  speed of the last step
///   m_dt_report                             rebuilt: the initial mesh's limits (the floor check
///                                           reads `used`; checked against the state)
///   m_history                               loaded apart (restore's `history`: results.h5
///                                           /history up to the checkpoint)
///   m_hist_slots                            rebuilt: found by name at the next sample
///   m_hist_reserve m_t_end m_press_ends m_hist_every m_prepared
///                                           rebuilt by prepare_run from the initial state
///                                           (m_hist_every checked against the state)
///   m_dt_free                               S  the growth cap's base
///   m_ke_ie_last                            S  KE/IE of the last sample (progress)
///   m_limit_penalty m_parallel              rebuilt: from the model
///   m_frames                                S  frames stored (the next frame's index)
///   m_progress m_stop                       not saved: the caller's callbacks
/// The element kernels keep no state of their own (bulk viscosity and hourglass forces come
/// from the current rates and the reference configuration), and the tools' search grids
/// are built from the tool geometry.
#include <algorithm>
#include <bit>
#include <stdexcept>

#include <fmt/format.h>

#include "core/simulation.hpp"

namespace lamiflow {

namespace {

// Scalars are packed into a few short arrays, in the order of these lists (results.h5
// /restart documents them as well: reports/README.md).
// clock: time, dt, dt_free, orient_elapsed
// energy: w_ext, e_visc, e_hg, w_int, e_initial, e_kappa, e_mass
// trackers: max_volume_error, max_volume_error_lft, max_penetration, ke_ie_last, press_speed,
//           quality min_sj, quality time, quality first_poor_time, quality position (3),
//           quality first_poor_position (3)
// press: gap, travel, dwell_left, factor, stall_time
// counters (int): step, frames, quality element, n_poor_max, n_inverted_max, press closed,
//                 press stalled, history samples, quality first_poor_element
// quality_behind_front (int): n_poor_behind_max, n_inverted_behind_max
// model (checked, not restored): n_nodes, n_elements, hist_every, bits of dt_report.used

std::int64_t bits_of(double v) { return std::bit_cast<std::int64_t>(v); }

std::size_t samples_of(const std::map<std::string, std::vector<double>>& history) {
  const auto it = history.find("time");
  return it == history.end() ? 0 : it->second.size();
}

/// The field `name` of a state's reals or ints, with the size the model needs.
template <class T>
const std::vector<T>& state_field(const std::map<std::string, std::vector<T>>& fields, const char* name, std::size_t n) {
  const auto it = fields.find(name);
  if (it == fields.end()) throw std::invalid_argument(fmt::format("restart state: no field '{}'", name));
  if (it->second.size() != n)
    throw std::invalid_argument(
        fmt::format("restart state: field '{}' has {} values, the model needs {}", name, it->second.size(), n));
  return it->second;
}

const std::vector<double>& real_field(const SimulationState& st, const char* name, std::size_t n) {
  return state_field(st.reals, name, n);
}

const std::vector<std::int64_t>& int_field(const SimulationState& st, const char* name, std::size_t n) {
  return state_field(st.ints, name, n);
}

}  // namespace

SimulationState Simulation::state() const {
  SimulationState st;
  auto& r = st.reals;
  auto& i = st.ints;
  r["x"] = m_x, r["y"] = m_y, r["z"] = m_z;
  r["vx"] = m_vx, r["vy"] = m_vy, r["vz"] = m_vz;
  r["mass"] = m_mass;
  r["rho"] = m_rho;
  if (!m_rho_in.empty()) {
    r["rho_in"] = m_rho_in;
    r["mass_full"] = m_mass_full;
    r["mass_trans"] = m_mass_trans;
  }
  for (int k = 0; k < 6; ++k) r[fmt::format("A{}", k)] = m_A[k];
  r["kappa"] = m_kappa;
  r["dte"] = m_dte;
  if (m_remap.n_columns() > 0) {  // the column remap moves material between elements
    r["V0"] = m_V0;
    r["remap"] = {m_e_remap, m_remap_courant, m_remap_tilt, static_cast<double>(m_remaps), m_remap_boundary,
                  static_cast<double>(m_remaps_with_undo), static_cast<double>(m_remap_undone)};
  }
  r["bc_reaction"] = m_bc_reaction;
  r["tool_offset"] = m_tool_offset;
  r["tool_force"] = m_tool_force;
  r["contact_margin"] = m_contact_margin;
  i["contact_tri"].assign(m_contact_tri.begin(), m_contact_tri.end());
  r["clock"] = {m_time, m_dt, m_dt_free, m_orient_elapsed};
  r["energy"] = {m_w_ext, m_e_visc, m_e_hg, m_w_int, m_e_initial, m_e_kappa, m_e_mass};
  r["trackers"] = {m_max_volume_error, m_max_volume_error_lft, m_max_penetration, m_ke_ie_last, m_press_speed,
                   m_quality.min_sj, m_quality.time, m_quality.first_poor_time,
                   m_quality.position[0], m_quality.position[1], m_quality.position[2],
                   m_quality.first_poor_position[0], m_quality.first_poor_position[1], m_quality.first_poor_position[2]};
  const PressState ps = m_press.state();
  r["press"] = {ps.gap, ps.travel, ps.dwell_left, ps.factor, ps.stall_time};
  i["counters"] = {m_step, m_frames, m_quality.element, m_quality.n_poor_max, m_quality.n_inverted_max,
                   ps.closed ? 1 : 0, ps.stalled ? 1 : 0, static_cast<std::int64_t>(samples_of(m_history)),
                   m_quality.first_poor_element};
  i["quality_behind_front"] = {m_quality.n_poor_behind_max, m_quality.n_inverted_behind_max};
  i["model"] = {static_cast<std::int64_t>(n_nodes()), static_cast<std::int64_t>(n_elements()), m_hist_every,
                bits_of(m_dt_report.used)};
  return st;
}

void Simulation::restore(const SimulationState& st, std::map<std::string, std::vector<double>> history) {
  if (m_step != 0) throw std::invalid_argument("restore: the simulation has already been stepped");
  // Derived run control (end time, history interval, reserve) from the initial state, as the
  // run that saved the state computed it; the state's own values then replace the rest.
  prepare_run();
  const auto& model = int_field(st, "model", 4);
  if (model[0] != static_cast<std::int64_t>(n_nodes()) || model[1] != static_cast<std::int64_t>(n_elements()))
    throw std::invalid_argument(fmt::format("restart state: {} nodes and {} elements, the model has {} and {}",
                                            model[0], model[1], n_nodes(), n_elements()));
  if (model[2] != m_hist_every || model[3] != bits_of(m_dt_report.used))
    throw std::invalid_argument(fmt::format(
        "restart state: initial step {:.17g} s and history interval {}, the model gives {:.17g} s and {}: not the "
        "same model",
        std::bit_cast<double>(model[3]), model[2], m_dt_report.used, m_hist_every));
  const std::size_t nn = n_nodes(), ne = n_elements();
  const auto take = [&](const char* name, std::vector<double>& dst) { dst = real_field(st, name, dst.size()); };
  take("x", m_x), take("y", m_y), take("z", m_z);
  take("vx", m_vx), take("vy", m_vy), take("vz", m_vz);
  take("mass", m_mass);
  take("rho", m_rho);
  const bool sms = !m_rho_in.empty();
  if (sms != (st.reals.count("rho_in") > 0))
    throw std::invalid_argument(fmt::format("restart state: selective mass scaling is {} there, {} in the model",
                                            sms ? "off" : "on", sms ? "on" : "off"));
  if (sms) {
    take("rho_in", m_rho_in);
    take("mass_full", m_mass_full);
    take("mass_trans", m_mass_trans);
    update_column_masses();  // the columns' masses (and m_mass, m_inv_mass) from the saved ones
  }
  for (std::size_t j = 0; j < nn; ++j) m_inv_mass[j] = 1.0 / m_mass[j];
  for (int k = 0; k < 6; ++k) m_A[k] = real_field(st, fmt::format("A{}", k).c_str(), ne);
  take("kappa", m_kappa);
  take("dte", m_dte);
  if ((m_remap.n_columns() > 0) != (st.reals.count("V0") > 0))
    throw std::invalid_argument("restart state: the column remap (time.remap_interval) differs from the model's");
  if (m_remap.n_columns() > 0) {
    take("V0", m_V0);
    const auto& rm = real_field(st, "remap", 7);
    m_e_remap = rm[0], m_remap_courant = rm[1], m_remap_tilt = rm[2], m_remaps = static_cast<long>(rm[3]);
    m_remap_boundary = rm[4];
    m_remaps_with_undo = static_cast<long>(rm[5]), m_remap_undone = static_cast<long>(rm[6]);
  }
  take("bc_reaction", m_bc_reaction);
  take("tool_offset", m_tool_offset);
  take("tool_force", m_tool_force);
  take("contact_margin", m_contact_margin);
  const auto& tri = int_field(st, "contact_tri", m_contact_tri.size());
  for (std::size_t j = 0; j < tri.size(); ++j) m_contact_tri[j] = static_cast<std::int32_t>(tri[j]);
  const auto& clock = real_field(st, "clock", 4);
  m_time = clock[0], m_dt = clock[1], m_dt_free = clock[2], m_orient_elapsed = clock[3];
  const auto& en = real_field(st, "energy", 7);
  m_w_ext = en[0], m_e_visc = en[1], m_e_hg = en[2], m_w_int = en[3], m_e_initial = en[4], m_e_kappa = en[5],
  m_e_mass = en[6];
  const auto& tr = real_field(st, "trackers", 14);
  m_max_volume_error = tr[0], m_max_volume_error_lft = tr[1], m_max_penetration = tr[2], m_ke_ie_last = tr[3];
  m_press_speed = tr[4];
  m_quality.min_sj = tr[5], m_quality.time = tr[6], m_quality.first_poor_time = tr[7];
  m_quality.position = {tr[8], tr[9], tr[10]};
  m_quality.first_poor_position = {tr[11], tr[12], tr[13]};
  const auto& pr = real_field(st, "press", 5);
  const auto& c = int_field(st, "counters", 9);
  const std::size_t samples = samples_of(history);
  for (const auto& [name, series] : history)
    if (series.size() != samples || static_cast<std::int64_t>(samples) != c[7])
      throw std::invalid_argument(fmt::format("restart: history '{}' has {} samples, the state was saved after {}", name,
                                              series.size(), c[7]));
  m_press.set_state({pr[0], pr[1], pr[2], pr[3], pr[4], c[5] != 0, c[6] != 0});
  m_step = c[0], m_frames = c[1];
  m_quality.element = c[2], m_quality.n_poor_max = c[3], m_quality.n_inverted_max = c[4];
  m_quality.first_poor_element = c[8];
  const auto& qb = int_field(st, "quality_behind_front", 2);
  m_quality.n_poor_behind_max = qb[0], m_quality.n_inverted_behind_max = qb[1];
  std::fill(m_fx.begin(), m_fx.end(), 0.0);
  std::fill(m_fy.begin(), m_fy.end(), 0.0);
  std::fill(m_fz.begin(), m_fz.end(), 0.0);
  // The history up to the state: the series are found by name at the next sample, and keep
  // the storage reserved for the run (no allocation in the step loop).
  for (auto& [name, series] : history) series.reserve(std::max(series.size(), m_hist_reserve));
  m_history = std::move(history);
  m_hist_slots.clear();
}

}  // namespace lamiflow
