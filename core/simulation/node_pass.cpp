/// \file node_pass.cpp
/// Node pass: central-difference update of the free DOFs, prescribed DOFs and their
/// reactions; tool motion and the press force.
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

namespace lamiflow {

using namespace kernel;

void Simulation::node_pass(double dt_old, double dt_new, StepSums& sums) {
  // Two passes, no allocation: the free DOFs of all nodes in parallel and vectorised, then
  // the prescribed DOFs, serially per boundary condition (a small set: the reactions are
  // summed in a fixed order, so they do not depend on the thread count).
  const std::size_t nn = n_nodes();
  const double dt_avg = 0.5 * (dt_old + dt_new);
  const double h_old = 0.5 * dt_old, h_new = 0.5 * dt_new;
  const double t_half = m_time + 0.5 * dt_new;
  double w_int = 0.0, w_ext = 0.0, ke = 0.0;
  int nonfinite = 0;
  double* const X[3] = {m_x.data(), m_y.data(), m_z.data()};
  double* const V[3] = {m_vx.data(), m_vy.data(), m_vz.data()};
  double* const F[3] = {m_fx.data(), m_fy.data(), m_fz.data()};
  const double* const mass = m_mass.data();
  const double* const inv_mass = m_inv_mass.data();
  const std::int32_t* const dof_bc = m_dof_bc.data();
  // Free DOFs: a = f / m, v^(n+1/2) = v^(n-1/2) + dt_avg a, x^(n+1) = x^n + dt v^(n+1/2), the
  // work increments with the mid-step velocity; W nodes at a time (kernel::Pack: GCC does not
  // vectorise this loop by itself, see kernel_common.hpp). Prescribed DOFs keep their values
  // here and are updated below.
  const std::size_t n_packs = (nn + W - 1) / W;
#pragma omp parallel if (m_parallel) reduction(+ : w_int, ke) reduction(| : nonfinite)
  {
    Pack pw = 0.0, pk = 0.0, bad = 0.0;
    // Dynamic blocks of 1024 nodes: on a shared machine a thread that is descheduled does not
    // hold up the others for a whole static share (each DOF is updated by one thread either
    // way, so the state does not depend on the schedule).
#pragma omp for schedule(dynamic, 256)
    for (std::size_t p = 0; p < n_packs; ++p) {
      const std::size_t i = p * W;
      const int n = static_cast<int>(std::min<std::size_t>(W, nn - i));
      const Pack m = load(mass + i, n), im = load(inv_mass + i, n);
#pragma GCC unroll 3
      for (int k = 0; k < 3; ++k) {
        // Lanes past n (the last pack) count as prescribed: they add nothing to the sums.
        const Mask free = negative(dof_bc + 3 * i + k, 3, n);
        const Pack f = load(F[k] + i, n), vo = load(V[k] + i, n), x = load(X[k] + i, n);
        const Pack vn = vo + dt_avg * f * im;
        pw -= select(free, f * (h_old * vo + h_new * vn), 0.0);
        pk += select(free, 0.5 * m * vn * vn, 0.0);
        bad = select(isfinite(vn), bad, select(free, 1.0, bad));
        store(V[k] + i, select(free, vn, vo), n);
        store(X[k] + i, select(free, x + dt_new * vn, x), n);
        store(F[k] + i, select(free, 0.0, f), n);
      }
    }
    for (int l = 0; l < W; ++l) {
      w_int += pw[l];
      ke += pk[l];
      nonfinite |= bad[l] != 0.0 ? 1 : 0;
    }
  }
  // Prescribed DOFs: the velocity of the condition, and the reaction of the support.
  for (std::size_t b = 0; b < m_spec.bcs.size(); ++b) {
    const BoundaryCondition& bc = m_spec.bcs[b];
    const double vn = bc.kind == BcKind::velocity ? bc.value * bc.history(t_half) : 0.0;
    double react = 0.0;
    for (const std::int32_t i : m_bc_nodes[b])
      for (int k = 0; k < 3; ++k) {
        if (dof_bc[3 * i + k] != static_cast<std::int32_t>(b)) continue;
        const double f = F[k][i], vo = V[k][i], m = mass[i];
        const double r = m * (vn - vo) / dt_avg - f;  // reaction of the support on the node
        react += r;
        w_ext += r * (h_old * vo + h_new * vn);
        w_int -= f * (h_old * vo + h_new * vn);
        ke += 0.5 * m * vn * vn;
        nonfinite |= std::isfinite(vn) ? 0 : 1;
        V[k][i] = vn;
        X[k][i] += dt_new * vn;
        F[k][i] = 0.0;
      }
    m_bc_reaction[b] = react;
  }
  const bool finite = nonfinite == 0;
  m_w_int += w_int;
  m_w_ext += w_ext;
  sums.ke = ke;
  if (!finite) {
    std::size_t bad = 0;
    for (std::size_t i = 0; i < nn; ++i)
      if (!std::isfinite(m_vx[i]) || !std::isfinite(m_vy[i]) || !std::isfinite(m_vz[i])) {
        bad = i;
        break;
      }
    throw SimulationError(fmt::format("step {}, t = {:.6g} s: node {} has a non-finite velocity (unstable run)",
                                      m_step, m_time, bad),
                          m_step, -1, m_time, {m_x[bad], m_y[bad], m_z[bad]});
  }
}

double Simulation::gap_of(std::size_t b) const {
  const BoundaryCondition& bc = m_spec.bcs[b];
  int k = 0;
  for (int c = 0; c < 3; ++c)
    if (bc.components[c]) k = c;
  const double* X = k == 0 ? m_x.data() : (k == 1 ? m_y.data() : m_z.data());
  const auto mean = [&](const std::vector<std::int32_t>& ids) {
    double s = 0.0;
    for (std::int32_t n : ids) s += X[n];
    return ids.empty() ? 0.0 : s / static_cast<double>(ids.size());
  };
  const double mine = mean(m_bc_nodes[b]);
  if (bc.gap_to.empty()) return mine;
  return std::abs(mine - mean(m_spec.mesh.node_sets.at(bc.gap_to)));
}

double Simulation::press_force() const {
  double f = 0.0;
  for (std::size_t k = 0; k < m_tools.size(); ++k)
    if (m_tools[k].spec().moving)
      for (int d = 0; d < 3; ++d) f -= m_tool_force[3 * k + d] * m_spec.press.direction[d];
  return f;
}

void Simulation::advance_tools(double dt) {
  if (!m_spec.press.enabled) return;
  m_press.advance(dt, m_press_speed);
  for (std::size_t k = 0; k < m_tools.size(); ++k)
    if (m_tools[k].spec().moving)
      for (int d = 0; d < 3; ++d) m_tool_offset[3 * k + d] = m_press.travel() * m_spec.press.direction[d];
}

}  // namespace lamiflow
