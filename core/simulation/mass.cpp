/// \file mass.cpp
/// Mass: lumped nodal masses, fixed, dynamic and selective mass scaling (README of core,
/// "Mass scaling"), kinetic energy.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>

#include <fmt/format.h>
#include <omp.h>

#include "core/element/hex8.hpp"
#include "core/materials/suspension_kernel.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/simulation/detail.hpp"
#include "core/simulation.hpp"

namespace lamiflow {

using namespace kernel;

static void element_limits(const Simulation& sim, const std::vector<std::int32_t>& conn,
                           const std::vector<double>& wave, const std::vector<double>& kappa,
                           std::size_t e, double& M, double& Ev, double& L, double* Lin = nullptr,
                           double* Ev_in = nullptr) {
  double x[8], y[8], z[8];
  gather_hex_nodes(conn, sim.x(), sim.y(), sim.z(), e, x, y, z);
  const Mat3<double> je = hex8::parametric_gradient(x, y, z);
  const double vol = 8.0 * det(je);
  double side = 0.0;
  const double amax = std::sqrt(hex8::max_face_area_sq(x, y, z, side));
  L = vol / amax;
  const MaterialSpec& ms = sim.spec().materials[sim.element_material(e)];
  double nu = 0.0;
  if (const auto* s = std::get_if<SuspensionParams>(&ms.law)) {
    M = kappa[e];
    const auto A = [&](int k) { return sim.orientation(k)[e]; };
    Ev = viscous_modulus(*s, Sym3<double>{A(0), A(1), A(2), A(3), A(4), A(5)});
    if (s->hourglass_model == HourglassModel::physical) {
      // The kernel's bound (suspension_kernel.hpp): the stiffest physical hourglass pattern of
      // the distorted element, combined with the linear modes.
      double il2[3];
      for (int m = 0; m < 3; ++m)
        il2[m] = 0.25 / (je.m[0][m] * je.m[0][m] + je.m[1][m] * je.m[1][m] + je.m[2][m] * je.m[2][m]);
      double hx[4][3], cc[4][3], kc, kin, cos2;
      hex8::hourglass_moments(x, y, z, hx);
      hex8::hourglass_c(hex8::inverse(je, det(je)), hx, cc);
      physical_hourglass_bound(il2, cc, kc, kin, cos2);
      nu = vol * 0.6 * Ev * s->hourglass * kin;
      Ev = combined_modulus(Ev, 0.6 * Ev * 0.25 * s->hourglass * kc * L * L, cos2);
    } else {
      nu = s->hourglass * (8.0 / 3.0) * 0.6 * Ev * std::sqrt(amax);
    }
  } else {
    M = wave[sim.element_material(e)];
    Ev = 0.0;
  }
  if (Lin) {
    *Lin = vol / std::sqrt(side);
    *Ev_in = Ev + nu * *Lin * *Lin / (4.0 * vol);
  }
}

void Simulation::setup_mass() {
  const std::size_t ne = n_elements();
  const TimeControl& tc = m_spec.time;
  const bool scale = tc.mass_scaling != MassScaling::off && tc.target_dt > 0.0;
  const bool sms = scale && tc.selective_mass;
  if (sms) {
    m_columns = build_mass_columns(m_conn, n_nodes(), m_dof_bc);
    m_rho_in = m_rho_phys;
  }
  m_dt_report = {};
  double wave = 1e300, visc = 1e300, comb = 1e300;
  for (std::size_t e = 0; e < ne; ++e) {
    double M, Ev, L, Lin, Ev_in;
    element_limits(*this, m_conn, m_wave_modulus, m_kappa, e, M, Ev, L, &Lin, &Ev_in);
    const double rho = m_rho_phys[e];
    wave = std::min(wave, L / std::sqrt(M / rho));
    if (Ev > 0.0) visc = std::min(visc, rho * L * L / (2.0 * Ev));
    const double dte = element_stable_dt(M, Ev, rho, L);
    if (dte < comb) {
      comb = dte;
      m_dt_report.limiting_element = static_cast<long>(e);
    }
    if (scale && dte * tc.safety < tc.target_dt)
      m_rho[e] = std::max(rho, density_for_stable_dt(M, Ev, L, tc.target_dt / tc.safety));
    if (sms) {
      // The translational density: what the in-plane modes need; the relative modes get m_rho.
      m_rho_in[e] = std::max(rho, density_for_stable_dt(M, Ev_in, Lin, tc.target_dt / tc.safety));
      m_rho[e] = std::max(m_rho[e], m_rho_in[e]);
    }
  }
  m_dt_report.wave = wave;
  m_dt_report.viscous = visc < 1e299 ? visc : std::numeric_limits<double>::infinity();
  m_dt_report.combined = comb;
  // Lumped nodal masses: an eighth of each element's (scaled) mass.
  std::fill(m_mass.begin(), m_mass.end(), 0.0);
  m_mass_phys = 0.0;
  double phys = 0.0;
  for (std::size_t e = 0; e < ne; ++e) {
    const double me = m_rho[e] * m_V0[e];
    phys += m_rho_phys[e] * m_V0[e];
    for (int a = 0; a < 8; ++a) m_mass[m_conn[8 * e + a]] += 0.125 * me;
  }
  m_mass_phys = phys;
  for (std::size_t i = 0; i < n_nodes(); ++i)
    if (!(m_mass[i] > 0.0))
      throw std::invalid_argument(fmt::format("node {} belongs to no element (zero mass)", i));
  if (sms) {
    // Columns: translational masses from rho_in, relative masses up to the lumped ones.
    m_mass_full = m_mass;
    m_mass_trans.assign(n_nodes(), 0.0);
    for (std::size_t e = 0; e < ne; ++e)
      for (int a = 0; a < 8; ++a) m_mass_trans[m_conn[8 * e + a]] += 0.125 * m_rho_in[e] * m_V0[e];
    update_column_masses();
  }
  for (std::size_t i = 0; i < n_nodes(); ++i) m_inv_mass[i] = 1.0 / m_mass[i];
  double used = 1e300;
  for (std::size_t e = 0; e < ne; ++e) {
    double M, Ev, L, Lin, Ev_in;
    element_limits(*this, m_conn, m_wave_modulus, m_kappa, e, M, Ev, L, &Lin, &Ev_in);
    used = std::min(used, element_stable_dt(M, Ev, m_rho[e], L));
    if (sms) used = std::min(used, element_stable_dt(M, Ev_in, m_rho_in[e], Lin));
  }
  m_dt = tc.dt > 0.0 ? tc.dt : tc.safety * used;
  m_dt_report.used = m_dt;
}

void Simulation::update_column_masses() {
  set_column_masses(m_columns, m_mass_trans, m_mass_full);
  for (std::size_t i = 0; i < n_nodes(); ++i) {
    m_mass[i] = m_columns.coupled(i) ? m_mass_trans[i] : m_mass_full[i];
    m_inv_mass[i] = 1.0 / m_mass[i];
  }
}

double Simulation::kinetic_energy() const {
  double ke = 0.0;
  for (std::size_t i = 0; i < n_nodes(); ++i)
    ke += 0.5 * m_mass[i] * (m_vx[i] * m_vx[i] + m_vy[i] * m_vy[i] + m_vz[i] * m_vz[i]);
  if (!m_rho_in.empty()) {
    const double* v[3] = {m_vx.data(), m_vy.data(), m_vz.data()};
    ke += relative_kinetic_energy(m_columns, v);
  }
  return ke;
}

void Simulation::apply_dynamic_mass_scaling() {
  const TimeControl& tc = m_spec.time;
  const bool sms = !m_rho_in.empty();
  bool changed = false;
  const double target = tc.target_dt / tc.safety * 1.1;  // 10 % margin: rescaled every 100 steps
  const double ke0 = sms ? kinetic_energy() : 0.0;
  for (std::size_t e = 0; e < n_elements(); ++e) {
    if (m_dte[e] >= tc.target_dt / tc.safety) continue;
    double M, Ev, L, Lin, Ev_in;
    element_limits(*this, m_conn, m_wave_modulus, m_kappa, e, M, Ev, L, &Lin, &Ev_in);
    double need = density_for_stable_dt(M, Ev, L, target);
    if (sms) {
      const double need_in = density_for_stable_dt(M, Ev_in, Lin, target);
      need = std::max(need, need_in);
      if (need_in > m_rho_in[e]) {
        const double dm = 0.125 * (need_in - m_rho_in[e]) * m_V0[e];
        for (int a = 0; a < 8; ++a) m_mass_trans[m_conn[8 * e + a]] += dm;
        m_rho_in[e] = need_in;
        changed = true;
      }
    }
    if (need > m_rho[e]) {
      const double dm = 0.125 * (need - m_rho[e]) * m_V0[e];
      for (int a = 0; a < 8; ++a) {
        const std::int32_t n = m_conn[8 * e + a];
        if (sms) {
          m_mass_full[n] += dm;
          continue;
        }
        m_mass[n] += dm;
        // Mass added at the current velocity carries kinetic energy that no force supplied:
        // book it so that the energy balance stays a real check.
        m_e_mass += 0.5 * dm * (m_vx[n] * m_vx[n] + m_vy[n] * m_vy[n] + m_vz[n] * m_vz[n]);
      }
      m_rho[e] = need;
      changed = true;
    }
  }
  if (!changed) return;
  if (sms) {
    update_column_masses();
    m_e_mass += kinetic_energy() - ke0;  // the same booking, for the translational and relative masses
  } else {
    for (std::size_t i = 0; i < n_nodes(); ++i) m_inv_mass[i] = 1.0 / m_mass[i];
  }
}

}  // namespace lamiflow
