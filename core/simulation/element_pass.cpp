/// \file element_pass.cpp
/// Element pass: the material kernels over the chunks of each colour, and the element checks.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <set>

#include <fmt/format.h>
#include <omp.h>

#include "core/element/chunk_kernels.hpp"
#include "core/element/hex8.hpp"
#include "core/materials/orthotropic_kernel.hpp"
#include "core/materials/suspension_kernel.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/simulation/detail.hpp"
#include "core/simulation.hpp"

namespace lamiflow {

using namespace kernel;

double Simulation::volume_ratio(std::size_t e) const {
  double x[8], y[8], z[8];
  gather_hex_nodes(m_conn, m_x, m_y, m_z, e, x, y, z);
  return 8.0 * det(hex8::parametric_gradient(x, y, z)) / m_V0[e];
}

std::array<double, 3> Simulation::element_centroid(std::size_t e) const {
  std::array<double, 3> c{0, 0, 0};
  for (int a = 0; a < 8; ++a) {
    const std::int32_t n = m_conn[8 * e + a];
    c[0] += 0.125 * (m_x.empty() ? m_spec.mesh.x[n] : m_x[n]);
    c[1] += 0.125 * (m_y.empty() ? m_spec.mesh.y[n] : m_y[n]);
    c[2] += 0.125 * (m_z.empty() ? m_spec.mesh.z[n] : m_z[n]);
  }
  return c;
}

// ---------------------------------------------------------------------------------------------
// Step phases
// ---------------------------------------------------------------------------------------------

Simulation::StepSums Simulation::element_pass(bool store, bool energy) {
  // Eq. (9) every time.orientation_interval steps over the time accumulated since the last
  // update, and on frame steps (stored fields carry the A of their time).
  const long k_orient = m_spec.time.orientation_interval;
  const bool orient_due = k_orient <= 1 || m_step % k_orient == 0 || store;
  const double dt_orient = orient_due ? m_orient_elapsed + m_dt : 0.0;
  m_orient_elapsed = orient_due ? 0.0 : m_orient_elapsed + m_dt;
  const StepIn in{m_x.data(), m_y.data(), m_z.data(), m_vx.data(), m_vy.data(), m_vz.data(),
                  m_conn.data(), m_dt, m_spec.time.bulk_q1, m_spec.time.bulk_q2, store, energy,
                  m_rho_in.empty() ? nullptr : m_rho_in.data(), dt_orient};
  SuspensionData sd{{m_A[0].data(), m_A[1].data(), m_A[2].data(), m_A[3].data(), m_A[4].data(), m_A[5].data()},
                    m_kappa.data(), m_dte.data(), m_V0.data(), m_rho.data(),
                    {m_sig[0].data(), m_sig[1].data(), m_sig[2].data(), m_sig[3].data(), m_sig[4].data(), m_sig[5].data()},
                    m_p.data(), m_jac.data(), m_eta.data()};
  OrthotropicData od{};
  if (!m_J0inv[0].empty()) {
    for (int k = 0; k < 9; ++k) od.J0inv[k] = m_J0inv[k].data();
    for (int k = 0; k < 12; ++k) {
      od.c0[k] = m_c0[k].data();
      od.khg[k] = m_khg[k].data();
    }
  }
  od.dte = m_dte.data();
  od.V0 = m_V0.data();
  od.rho = m_rho.data();
  for (int k = 0; k < 6; ++k) od.sig[k] = m_sig[k].data();
  od.p = m_p.data();
  od.jac = m_jac.data();
  od.eta = m_eta.data();

  StepSums total;
  const kernel::ChunkKernels& kern = kernel::chunk_kernels();
  double* fx = m_fx.data();
  double* fy = m_fy.data();
  double* fz = m_fz.data();
#pragma omp parallel if (m_parallel)
  {
    StepSums loc;
    for (const auto& color : m_colors) {
#pragma omp for schedule(dynamic, 1)
      for (std::size_t k = 0; k < color.size(); ++k) {
        const Chunk& ch = m_chunks[color[k]];
        const MaterialSpec& ms = m_spec.materials[ch.material];
        long bad = -1;
        if (const auto* s = std::get_if<SuspensionParams>(&ms.law)) {
          const bool fast = s->orientation.model == orientation::Model::jeffery &&
                            s->orientation.closure == orientation::Closure::quadratic &&
                            s->scheme == orientation::Scheme::euler;
          const bool tensor = s->viscosity == ViscosityModel::tensor;
          const bool adaptive = s->kappa_mode == KappaMode::adaptive;
          // One dispatch per chunk, outside the element loop (STYLE.md 3).
          kern.suspension[kernel::suspension_index(tensor, adaptive, fast)](
              in, *s, sd, ch.begin, ch.end, fx, fy, fz, loc.p_int, loc.p_visc, loc.p_hg, loc.e_stored,
              loc.max_vol_err_lft, bad);
        } else {
          const auto& C = m_stiffness[ch.material];
          const double mwave = m_wave_modulus[ch.material];
          kern.orthotropic(in, C, mwave, od, ch.begin, ch.end, fx, fy, fz, loc.p_int, loc.p_visc,
                           loc.e_hg_stored, loc.e_stored, loc.max_vol_err, bad);
        }
        for (std::size_t e = ch.begin; e < ch.end; ++e)
          if (m_dte[e] < loc.dt_min) {
            loc.dt_min = m_dte[e];
            loc.dt_elem = static_cast<long>(e);
          }
        if (bad >= 0 && (loc.bad_elem < 0 || bad < loc.bad_elem)) loc.bad_elem = bad;
      }
    }
#pragma omp critical(lamiflow_sums)
    {
      total.p_int += loc.p_int;
      total.p_visc += loc.p_visc;
      total.p_hg += loc.p_hg;
      total.e_stored += loc.e_stored;
      total.e_hg_stored += loc.e_hg_stored;
      total.max_vol_err_lft = std::max(total.max_vol_err_lft, loc.max_vol_err_lft);
      total.max_vol_err = std::max({total.max_vol_err, loc.max_vol_err, loc.max_vol_err_lft});
      if (loc.dt_min < total.dt_min || (loc.dt_min == total.dt_min && loc.dt_elem < total.dt_elem)) {
        total.dt_min = loc.dt_min;
        total.dt_elem = loc.dt_elem;
      }
      if (loc.bad_elem >= 0 && (total.bad_elem < 0 || loc.bad_elem < total.bad_elem))
        total.bad_elem = loc.bad_elem;
    }
  }
  m_element_cycles += static_cast<long>(n_elements());
  return total;
}

void Simulation::check_elements(const StepSums& s) const {
  if (s.bad_elem >= 0) {
    const auto p = element_centroid(static_cast<std::size_t>(s.bad_elem));
    throw SimulationError(
        fmt::format("step {}, t = {:.6g} s: element {} (layer {}) at ({:.4g}, {:.4g}, {:.4g}) mm "
                    "is inverted or non-finite (time step {:.3g} s; unstable: reduce time.safety "
                    "or increase mass scaling)",
                    m_step, m_time, s.bad_elem, m_spec.mesh.layer[s.bad_elem], p[0], p[1], p[2], m_dt),
        m_step, s.bad_elem, m_time, p);
  }
  if (!std::isfinite(s.p_int) || !std::isfinite(s.dt_min)) {
    const long e = s.dt_elem >= 0 ? s.dt_elem : 0;
    const auto p = element_centroid(static_cast<std::size_t>(e));
    throw SimulationError(fmt::format("step {}, t = {:.6g} s: non-finite internal power near element {}",
                                      m_step, m_time, e),
                          m_step, e, m_time, p);
  }
}

}  // namespace lamiflow
