/// \file remap.cpp
/// The column remap of the LFT layers as a phase of the step (advance_clock, every
/// time.remap_interval steps): core/mesh/column_remap.hpp moves the nodes and advects the
/// element fields; here the masses follow the material and the energy the remap changes is
/// booked, so that the balance stays a check (core/README.md "Column remap of the LFT layers").
#include <algorithm>
#include <cmath>
#include <variant>

#include "core/element/hex8.hpp"
#include "core/mesh/element_nodes.hpp"
#include "core/simulation/detail.hpp"
#include "core/simulation.hpp"

namespace lamiflow {

using namespace kernel;

void Simulation::setup_remap() {
  if (m_spec.time.remap_interval <= 0) return;
  const std::size_t ne = n_elements();
  std::vector<std::uint8_t> susp(ne, 0);
  for (std::size_t e = 0; e < ne; ++e)
    susp[e] = std::holds_alternative<SuspensionParams>(m_spec.materials[element_material(e)].law) ? 1 : 0;
  m_remap = build_column_remap(m_conn, susp, n_nodes(), m_dof_bc, m_x, m_y, m_z);
  if (m_remap.n_columns() == 0) return;
  m_remap_dV0.assign(ne, 0.0);
  m_remap_dx.assign(3 * n_nodes(), 0.0);
  m_surface_index.assign(n_nodes(), -1);
  for (std::size_t s = 0; s < m_surface_nodes.size(); ++s)
    m_surface_index[static_cast<std::size_t>(m_surface_nodes[s])] = static_cast<std::int32_t>(s);
}

/// Stored penalty energy of the suspension elements the remap changes, mJ: 1/2 kappa (J - 1)^2 V0
/// with the element's kappa, as the kernel stores it (kappa_mode fixed and limit; with the
/// adaptive kappa of Eq. 19 the kernel's compression value differs and this booking is approximate).
/// With `volumes` (per element, those before the move) the volumes are read, else measured.
static double penalty_energy(const ColumnRemapPlan& plan, std::span<const std::int32_t> conn, const double* x,
                             const double* y, const double* z, std::size_t nn, const double* V0, const double* kappa,
                             const double* volumes = nullptr) {
  double e_sum = 0.0;
  for (std::int32_t e : plan.lft_elements) {
    double vol = 0.0;
    if (volumes) {
      vol = volumes[e];
    } else {
      double px[8], py[8], pz[8];
      gather_hex_nodes(conn, {x, nn}, {y, nn}, {z, nn}, static_cast<std::size_t>(e), px, py, pz);
      vol = 8.0 * det(hex8::parametric_gradient(px, py, pz));
    }
    const double j = vol / V0[e];
    e_sum += 0.5 * kappa[e] * (j - 1.0) * (j - 1.0) * V0[e];
  }
  return e_sum;
}

void Simulation::remap_lft() {
  const std::size_t nn = n_nodes();
  const double ke0 = kinetic_energy();
  ColumnRemapFields f{m_x.data(), m_y.data(), m_z.data(), m_V0.data(),
                      {m_A[0].data(), m_A[1].data(), m_A[2].data(), m_A[3].data(), m_A[4].data(), m_A[5].data()},
                      m_kappa.data()};
  ColumnRemapStats st = move_column_nodes(m_remap, m_conn, m_dof_bc, f, m_remap_dx);
  // The penalty energy before: from the volumes the move recorded before it (V0, kappa unchanged).
  const double es0 = penalty_energy(m_remap, m_conn, m_x.data(), m_y.data(), m_z.data(), nn, m_V0.data(),
                                    m_kappa.data(), m_remap.vol.data());
  // A moved node does not go into a mold: the tangent-plane move can put an outer node inside a
  // convex (or faceted) mold by about s^2 / 2R, which the kinematic contact would take back as a
  // normal velocity kick of d / dt the next step; such a node is put back onto the surface.
  // One that the move lifted off a concave mold by as much is left there (pulling it down
  // would squeeze its elements). Inner nodes of a column with several elements through the
  // layer are checked too: on a symmetry plane or a free edge they are surface nodes, and where
  // the layer is crushed against a mold edge they touch it (a middle node moved 0.06 mm into
  // the flange fillet came back at 1,200 mm/s and stopped the run, core/README.md).
  const std::size_t nt = m_tools.size();
  for (std::size_t k = 0; k < m_remap.col_nodes.size() && nt > 0; ++k) {
    const auto n = static_cast<std::size_t>(m_remap.col_nodes[k]);
    const std::int32_t s = m_surface_index[n];
    if (s < 0) continue;
    double* u = &m_remap_dx[3 * n];
    if (u[0] == 0.0 && u[1] == 0.0 && u[2] == 0.0) continue;
    const double moved = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    for (std::size_t k = 0; k < nt; ++k) {
      // Clear of this mesh tool by more than the move (its search margin): nothing to do.
      if (!m_contact_margin.empty() && m_tools[k].spec().shape == ToolShape::mesh &&
          m_contact_margin[static_cast<std::size_t>(s) * nt + k] > moved + 0.05)
        continue;
      const double* off = &m_tool_offset[3 * k];
      const double p[3] = {m_x[n] - off[0], m_y[n] - off[1], m_z[n] - off[2]};
      double nrm[3];
      std::int32_t hint = m_contact_tri.empty() ? -1 : m_contact_tri[static_cast<std::size_t>(s) * nt + k];
      const double d = m_tools[k].signed_distance(p, nrm, &hint);
      if (!std::isfinite(d) || !(d < 0.0)) continue;
      double* X[3] = {&m_x[n], &m_y[n], &m_z[n]};
      for (int q = 0; q < 3; ++q) {
        if (m_dof_bc[3 * n + static_cast<std::size_t>(q)] >= 0) continue;
        *X[q] -= d * nrm[q];
        u[q] -= d * nrm[q];
      }
    }
  }
  undo_harmful_moves(m_remap, m_conn, f, m_remap_dx, st);
  advect_column_fields(m_remap, m_conn, f, m_remap_dV0, m_remap_dx, st);
  ++m_remaps;
  if (st.undone > 0) ++m_remaps_with_undo;
  m_remap_undone += static_cast<long>(st.undone);
  m_remap_courant = std::max(m_remap_courant, st.max_courant);
  m_remap_tilt = std::max(m_remap_tilt, st.max_tilt_before);
  m_remap_boundary += st.boundary_volume;
  // The masses follow the material: an element's (scaled) mass is rho V0.
  const bool sms = !m_rho_in.empty();
  for (std::int32_t e : m_remap.lft_elements) {
    const auto ue = static_cast<std::size_t>(e);
    const double dv = m_remap_dV0[ue];
    if (dv == 0.0) continue;
    for (int a = 0; a < 8; ++a) {
      const auto n = static_cast<std::size_t>(m_conn[8 * ue + static_cast<std::size_t>(a)]);
      if (sms) {
        m_mass_full[n] += 0.125 * m_rho[ue] * dv;
        m_mass_trans[n] += 0.125 * m_rho_in[ue] * dv;
      } else {
        m_mass[n] += 0.125 * m_rho[ue] * dv;
        m_inv_mass[n] = 1.0 / m_mass[n];
      }
    }
  }
  if (sms) update_column_masses();
  // A moved node's contact search margin shrinks by how far it went.
  if (nt > 0 && !m_contact_margin.empty())
    for (std::size_t k = 0; k < m_remap.col_nodes.size(); ++k) {
      const auto n = static_cast<std::size_t>(m_remap.col_nodes[k]);
      const std::int32_t s = m_surface_index[n];
      if (s < 0) continue;
      const double* u = &m_remap_dx[3 * n];
      const double d = std::sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
      for (std::size_t t = 0; t < nt; ++t) {
        double& m = m_contact_margin[static_cast<std::size_t>(s) * nt + t];
        m = std::max(0.0, m - d);
      }
    }
  const double es1 = penalty_energy(m_remap, m_conn, m_x.data(), m_y.data(), m_z.data(), nn, m_V0.data(), m_kappa.data());
  m_e_remap += (kinetic_energy() - ke0) + (es1 - es0);
}

}  // namespace lamiflow
