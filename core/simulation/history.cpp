/// \file history.cpp
/// History samples, the energy and volume checks, and the quasi-static figures.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>
#include <string>
#include <type_traits>

#include <fmt/format.h>
#include <omp.h>

#include "core/element/hex8.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/simulation/detail.hpp"
#include "core/simulation.hpp"

namespace lamiflow {

using namespace kernel;

Simulation::ElementQuality Simulation::element_quality() const {
  // Corner scaled Jacobian of every element (hex8::corner_scaled_jacobian), on history steps.
  const std::size_t ne = n_elements();
  const double limit = m_spec.time.min_corner_jacobian;
  ElementQuality q;
  double best = 2.0;
  long best_e = -1, n_poor = 0, n_inv = 0, n_poor_b = 0, n_inv_b = 0;
#pragma omp parallel if (m_parallel)
  {
    double lb = 2.0;
    long le = -1, lp = 0, li = 0, lpb = 0, lib = 0;
#pragma omp for schedule(static)
    for (std::size_t e = 0; e < ne; ++e) {
      double x[8], y[8], z[8];
      gather_hex_nodes(m_conn, m_x, m_y, m_z, e, x, y, z);
      const double sj = hex8::corner_scaled_jacobian(x, y, z);
      const long behind = m_front_band[e] ? 0 : 1;
      if (sj < limit) lp += 1, lpb += behind;
      if (sj <= 0.0) li += 1, lib += behind;
      if (sj < lb) {
        lb = sj;
        le = static_cast<long>(e);
      }
    }
#pragma omp critical(lamiflow_quality)
    {
      n_poor += lp;
      n_inv += li;
      n_poor_b += lpb;
      n_inv_b += lib;
      if (lb < best || (lb == best && le < best_e)) {
        best = lb;
        best_e = le;
      }
    }
  }
  q.min_sj = best;
  q.element = best_e;
  q.n_poor = n_poor;
  q.n_inverted = n_inv;
  q.n_poor_behind = n_poor_b;
  q.n_inverted_behind = n_inv_b;
  return q;
}

void Simulation::record_history(const StepSums& s) {
  // The series are looked up by name on the first sample only; later samples append through
  // the cached pointers (std::map keeps its nodes in place) into storage reserved for the run's
  // estimated number of samples: no allocation in the step loop (test AllocationFree).
  const bool first = m_hist_slots.empty();
  std::size_t slot = 0;
  const auto put = [&](const auto& key, double v) {
    if (first) {
      std::string name;
      if constexpr (std::is_invocable_v<decltype(key)>) name = key();
      else name = key;
      std::vector<double>& series = m_history[name];
      series.reserve(m_hist_reserve);
      m_hist_slots.push_back(&series);
    }
    m_hist_slots[slot++]->push_back(v);
  };
  put("time", m_time);
  put("dt", m_dt);
  put("kinetic_energy", s.ke);
  put("internal_energy", s.e_stored);
  put("viscous_dissipation", m_e_visc);
  put("hourglass_energy", m_e_hg + s.e_hg_stored);
  put("hourglass_energy_woven", s.e_hg_stored);
  put("external_work", m_w_ext);
  double mass = 0.0;
  for (std::size_t e = 0; e < n_elements(); ++e) mass += m_rho[e] * m_V0[e];
  if (!m_rho_in.empty()) {
    // Selective: the added mass that moves with the charge is the translational one; the
    // relative modes' mass is reported apart.
    put("selective_mass_ratio", mass / m_mass_phys - 1.0);
    mass = 0.0;
    for (const double m : m_mass) mass += m;
  }
  put("added_mass_ratio", mass / m_mass_phys - 1.0);
  put("mass_scaling_energy", m_e_mass);
  if (m_limit_penalty) put("kappa_energy", m_e_kappa);
  if (m_remap.n_columns() > 0) {
    put("remap_energy", m_e_remap);
    put("remap_boundary_volume", m_remap_boundary);
    put("remap_columns_undone", static_cast<double>(m_remap_undone));
  }
  const double bal = m_w_ext + m_e_mass + m_e_kappa + m_e_remap + m_e_initial - (s.ke + s.e_stored + m_e_visc + m_e_hg + s.e_hg_stored);
  put("energy_error", bal);
  put("max_volume_error", s.max_vol_err);
  put("max_volume_error_lft", s.max_vol_err_lft);
  const ElementQuality q = element_quality();
  put("min_corner_jacobian", q.min_sj);
  put("poor_elements", static_cast<double>(q.n_poor));
  put("poor_elements_behind_front", static_cast<double>(q.n_poor_behind));
  m_quality.n_inverted_max = std::max(m_quality.n_inverted_max, q.n_inverted);
  m_quality.n_poor_max = std::max(m_quality.n_poor_max, q.n_poor);
  m_quality.n_inverted_behind_max = std::max(m_quality.n_inverted_behind_max, q.n_inverted_behind);
  m_quality.n_poor_behind_max = std::max(m_quality.n_poor_behind_max, q.n_poor_behind);
  if (q.min_sj < m_quality.min_sj) {
    m_quality.min_sj = q.min_sj;
    m_quality.element = q.element;
    m_quality.time = m_time;
    m_quality.position = element_centroid(static_cast<std::size_t>(q.element));
  }
  if (q.n_poor > 0 && m_quality.first_poor_time < 0.0) {
    m_quality.first_poor_time = m_time;
    m_quality.first_poor_element = q.element;
    m_quality.first_poor_position = element_centroid(static_cast<std::size_t>(q.element));
  }
  int n_press = 0;
  if (m_spec.press.enabled) {
    put("gap", m_press.gap());
    put("press_force", press_force());
    put("press_speed", m_press_speed);
    ++n_press;
  }
  if (!m_tools.empty()) {
    put("max_penetration", m_max_penetration);
    for (std::size_t k = 0; k < m_tools.size(); ++k) {
      const double* f = &m_tool_force[3 * k];
      put([&] { return "tool_force_" + m_tools[k].spec().name; }, std::sqrt(f[0] * f[0] + f[1] * f[1] + f[2] * f[2]));
    }
  }
  for (std::size_t b = 0; b < m_spec.bcs.size(); ++b) {
    if (!m_spec.bcs[b].press) continue;
    const auto suffix = [&] { return n_press == 0 ? std::string() : fmt::format("_{}", n_press); };
    const double sign = m_spec.bcs[b].value >= 0.0 ? 1.0 : -1.0;
    put([&] { return "gap" + suffix(); }, gap_of(b));
    put([&] { return "press_force" + suffix(); }, sign * m_bc_reaction[b]);
    ++n_press;
  }
  bool adaptive = false;
  for (const auto& m : m_spec.materials)
    if (const auto* sp = std::get_if<SuspensionParams>(&m.law)) adaptive |= sp->kappa_mode != KappaMode::fixed;
  if (adaptive) {
    double sum = 0.0;
    long n = 0;
    for (std::size_t e = 0; e < n_elements(); ++e)
      if (std::holds_alternative<SuspensionParams>(m_spec.materials[element_material(e)].law)) {
        sum += m_kappa[e];
        ++n;
      }
    put("kappa_mean", n ? sum / n : 0.0);
  }
  m_max_volume_error = std::max(m_max_volume_error, s.max_vol_err);
  m_max_volume_error_lft = std::max(m_max_volume_error_lft, s.max_vol_err_lft);
}

void Simulation::check_energy(const StepSums& s) const {
  // An unstable explicit run creates energy: the balance W_ext = KE + IE + D + E_hg, which
  // holds to a fraction of a percent in a stable run (V8), is off by orders of magnitude.
  const auto& h = m_history;
  const double w = std::abs(h.at("external_work").back());
  const double err = std::abs(h.at("energy_error").back());
  const double scale = std::max({w, s.ke + s.e_stored + m_e_visc, 1e-30});
  if (m_step > 10 && err > m_spec.time.energy_tolerance * scale) {
    const long e = s.dt_elem >= 0 ? s.dt_elem : 0;
    const auto p = element_centroid(static_cast<std::size_t>(e));
    throw SimulationError(
        fmt::format("step {}, t = {:.6g} s: energy balance error {:.3g} % exceeds time.energy_tolerance = {:g} "
                    "(the run is unstable or the step too large); smallest stable step at element {} ({:.4g}, "
                    "{:.4g}, {:.4g}) mm",
                    m_step, m_time, 100.0 * err / scale, m_spec.time.energy_tolerance, e, p[0], p[1], p[2]),
        m_step, e, m_time, p);
  }
  if (s.max_vol_err > m_spec.time.max_volume_change) {
    // Find the element (rare path): J = V / V0 from the current positions.
    long worst = 0;
    double wv = -1.0;
    for (std::size_t e = 0; e < n_elements(); ++e) {
      const double j = volume_ratio(e);
      if (std::abs(j - 1.0) > wv) {
        wv = std::abs(j - 1.0);
        worst = static_cast<long>(e);
      }
    }
    const auto p = element_centroid(static_cast<std::size_t>(worst));
    throw SimulationError(
        fmt::format("step {}, t = {:.6g} s: element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm changed its volume "
                    "by {:.3g} % (time.max_volume_change = {:g}): unstable, or kappa far too small",
                    m_step, m_time, worst, m_spec.mesh.layer[worst], p[0], p[1], p[2], 100.0 * wv,
                    m_spec.time.max_volume_change),
        m_step, worst, m_time, p);
  }
}

QuasiStatic quasi_static(const std::map<std::string, std::vector<double>>& h) {
  QuasiStatic q;
  const auto& ke = h.at("kinetic_energy");
  const auto& ie = h.at("internal_energy");
  const auto& dv = h.at("viscous_dissipation");
  const auto& hg = h.at("hourglass_energy");
  const auto& w = h.at("external_work");
  const auto& th = h.at("time");
  // IE: the internal work (stored + viscous dissipation + hourglass), as an explicit code's
  // ALLIE for a viscous material.
  const auto ratio = [&](std::size_t i) {
    const double e = ie[i] + dv[i] + hg[i];
    return e > 0.0 ? ke[i] / e : std::numeric_limits<double>::infinity();
  };
  const std::size_t n = ke.size();
  if (n == 0) return q;
  q.ke_ie_final = ratio(n - 1);
  for (std::size_t i = 0; i < n; ++i)
    if (th[i] >= 0.5 * th.back()) {
      q.ke_ie_max_late = std::max(q.ke_ie_max_late, ratio(i));
      if (std::abs(w[i]) > 0.0) q.ke_w_max_late = std::max(q.ke_w_max_late, ke[i] / std::abs(w[i]));
    }
  const double ie_end = ie[n - 1] + dv[n - 1] + hg[n - 1];
  // A series' share of IE: at the end, and the largest over the samples whose IE is at least
  // 1 % of the final IE (before that both are round-off sized).
  const auto share = [&](const std::vector<double>& part, double& final_share, double& max_share) {
    const auto at = [&](std::size_t i) {
      const double e = ie[i] + dv[i] + hg[i];
      return e > 0.0 ? part[i] / e : 0.0;
    };
    final_share = at(n - 1);
    for (std::size_t i = 0; i < n; ++i)
      if (ie[i] + dv[i] + hg[i] >= 0.01 * ie_end) max_share = std::max(max_share, at(i));
  };
  share(hg, q.hg_ie_final, q.hg_ie_max);
  if (const auto hw = h.find("hourglass_energy_woven"); hw != h.end() && hw->second.size() == n)
    share(hw->second, q.hg_woven_ie_final, q.hg_woven_ie_max);
  q.gap = std::numeric_limits<double>::quiet_NaN();
  const auto g = h.find("gap");
  if (g != h.end() && g->second.size() == n)
    for (std::size_t i = n; i-- > 0;) {
      if (!(ratio(i) < 0.05)) break;
      q.gap = g->second[i];
    }
  return q;
}

}  // namespace lamiflow
