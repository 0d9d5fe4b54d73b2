/// \file contact_pass.cpp
/// Contact with rigid tools (seed Section 4: rigid molds, frictionless hard contact).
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

// ---------------------------------------------------------------------------------------------
// Contact with rigid tools (seed Section 4: rigid molds, frictionless hard contact)
// ---------------------------------------------------------------------------------------------

void Simulation::setup_contact() {
  m_contact_force.assign(n_nodes(), 0.0);
  if (m_spec.tools.empty()) {
    if (m_spec.press.enabled) throw std::invalid_argument("[press] needs at least one [[tools]] entry with motion = \"press\"");
    return;
  }
  // Boundary faces: faces of exactly one element. Their nodes are the only ones searched.
  constexpr int F[6][4] = {{0, 3, 2, 1}, {4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
  std::map<std::array<std::int32_t, 4>, std::pair<int, std::array<std::int32_t, 4>>> faces;
  for (std::size_t e = 0; e < n_elements(); ++e)
    for (const auto& f : F) {
      std::array<std::int32_t, 4> ids{m_conn[8 * e + f[0]], m_conn[8 * e + f[1]], m_conn[8 * e + f[2]], m_conn[8 * e + f[3]]};
      std::array<std::int32_t, 4> key = ids;
      std::sort(key.begin(), key.end());
      auto& slot = faces[key];
      ++slot.first;
      slot.second = ids;
    }
  std::vector<char> on_surface(n_nodes(), 0);
  for (const auto& [k, v] : faces)
    if (v.first == 1) {
      m_boundary_faces.push_back(v.second);
      for (std::int32_t n : v.second) on_surface[n] = 1;
    }
  for (std::size_t i = 0; i < n_nodes(); ++i)
    if (on_surface[i]) m_surface_nodes.push_back(static_cast<std::int32_t>(i));
  // Search band of mesh tools: a few element sizes (nodes move far less than that per step).
  // Search band of mesh tools: about one element size. A node farther than the band from a
  // tool is not searched again until it (or the tool) has moved by its last known distance
  // (m_contact_margin), so the band only bounds how far a query looks, not the motion.
  double band = m_spec.contact_band;
  if (!(band > 0.0)) {
    double vol = 0.0;
    for (double v : m_V0) vol += v;
    band = std::cbrt(vol / static_cast<double>(n_elements()));
  }
  m_contact_band = band;
  if (m_spec.tools.size() > MAX_TOOLS)
    throw std::invalid_argument(fmt::format("{} tools given; at most {} are supported", m_spec.tools.size(), MAX_TOOLS));
  bool any_moving = false;
  for (const ToolSpec& t : m_spec.tools) {
    if (t.shape == ToolShape::mesh) validate_surface(t.name, t.surface);
    m_tools.emplace_back(t, band);
    any_moving |= t.moving;
  }
  if (any_moving && !m_spec.press.enabled) throw std::invalid_argument("a tool has motion = \"press\" but there is no [press] section");
  m_tool_offset.assign(3 * m_tools.size(), 0.0);
  m_contact_margin.assign(m_surface_nodes.size() * m_tools.size(), 0.0);
  m_contact_tri.assign(m_surface_nodes.size() * m_tools.size(), -1);
  m_tool_velocity.assign(3 * m_tools.size(), 0.0);
  m_tool_force.assign(3 * m_tools.size(), 0.0);
  if (!m_rho_in.empty()) {
    for (const ToolSpec& t : m_spec.tools)
      if (t.friction > 0.0)
        throw std::invalid_argument(fmt::format(
            "tool '{}' has friction = {:g}: time.selective_mass = \"columns\" supports frictionless tools only "
            "(set friction = 0 or time.selective_mass = \"off\")", t.name, t.friction));
    // The surface nodes of each column, for the column contact solve.
    const std::size_t ns = m_surface_nodes.size();
    m_ct_alpha.assign(ns * m_tools.size(), 0.0);
    m_ct_kind.assign(ns * m_tools.size(), 0);
    m_ct_n.assign(3 * ns * m_tools.size(), 0.0);
    std::vector<std::pair<std::int32_t, std::int32_t>> by_col;
    for (std::size_t s = 0; s < ns; ++s)
      if (const std::int32_t c = m_columns.column_of[m_surface_nodes[s]]; c >= 0)
        by_col.emplace_back(c, static_cast<std::int32_t>(s));
    std::sort(by_col.begin(), by_col.end());
    for (std::size_t j = 0; j < by_col.size(); ++j) {
      if (j == 0 || by_col[j].first != by_col[j - 1].first) {
        m_ct_cols.push_back(by_col[j].first);
        m_ct_col_start.push_back(static_cast<std::int32_t>(j));
      }
      m_ct_col_surf.push_back(by_col[j].second);
    }
    m_ct_col_start.push_back(static_cast<std::int32_t>(by_col.size()));
  }
  // A charge that starts inside a tool is an input error (it would be expelled violently).
  const double tol = 1e-6 * std::max(1.0, band);
  for (std::size_t k = 0; k < m_tools.size(); ++k)
    for (std::int32_t i : m_surface_nodes) {
      const double p[3] = {m_x[i], m_y[i], m_z[i]};
      double nrm[3];
      const double d = m_tools[k].signed_distance(p, nrm);
      if (d < -tol)
        throw std::invalid_argument(fmt::format(
            "node {} at ({:.4g}, {:.4g}, {:.4g}) mm starts {:.4g} mm inside tool '{}': move the charge or the tool "
            "(a tool's normal points towards the charge)",
            i, p[0], p[1], p[2], -d, m_tools[k].spec().name));
    }
  if (m_spec.press.enabled) {
    PressSpec ps = m_spec.press;
    const double dn = std::sqrt(ps.direction[0] * ps.direction[0] + ps.direction[1] * ps.direction[1] + ps.direction[2] * ps.direction[2]);
    if (!(dn > 0.0)) throw std::invalid_argument("press.direction must be non-zero");
    for (double& c : ps.direction) c /= dn;
    if (!(ps.initial_gap > 0.0)) {
      // From the tools' reference points along the closing direction.
      const ToolSpec* mov = nullptr;
      const ToolSpec* fix = nullptr;
      for (const ToolSpec& t : m_spec.tools) (t.moving ? mov : fix) = (t.moving ? (mov ? mov : &t) : (fix ? fix : &t));
      if (!mov || !fix || mov->shape == ToolShape::mesh || fix->shape == ToolShape::mesh)
        throw std::invalid_argument("press.initial_gap is 0: give it explicitly (mm) when the tools are meshes");
      double g = 0.0;
      for (int d = 0; d < 3; ++d) g += (fix->point[d] - mov->point[d]) * ps.direction[d];
      ps.initial_gap = g;
    }
    m_spec.press = ps;
    m_press = Press(ps);
  }
}

void Simulation::contact_pass(double dt_old, double dt_new, bool measure) {
  if (m_tools.empty()) return;
  const auto t0 = std::chrono::steady_clock::now();
  const std::size_t nt = m_tools.size();
  const double dt_avg = 0.5 * (dt_old + dt_new);
  for (std::size_t k = 0; k < nt; ++k)
    for (int d = 0; d < 3; ++d)
      m_tool_velocity[3 * k + d] = m_tools[k].spec().moving ? m_press_speed * m_spec.press.direction[d] : 0.0;
  // No allocation in the step loop: per-thread force sums on the stack (at most MAX_TOOLS).
  double force[3 * MAX_TOOLS] = {};
  double work = 0.0, pen = 0.0;
  const std::int64_t ns = static_cast<std::int64_t>(m_surface_nodes.size());
#pragma omp parallel if (m_parallel)
  {
    double f_loc[3 * MAX_TOOLS] = {};
    double w_loc = 0.0, pen_loc = 0.0;
#pragma omp for schedule(static)
    for (std::int64_t s = 0; s < ns; ++s) {
      const std::int32_t i = m_surface_nodes[s];
      m_contact_force[i] = 0.0;
      // A node of a coupled column (selective mass) only records its constraints here; they
      // are solved per column below (contact_columns), where the column's masses couple them.
      const bool coupled = !m_rho_in.empty() && m_columns.coupled(static_cast<std::size_t>(i));
      if (coupled)
        for (std::size_t k = 0; k < nt; ++k) m_ct_kind[static_cast<std::size_t>(s) * nt + k] = 0;
      // Components with a prescribed velocity (symmetry planes, supports) keep it: contact
      // acts on the free components only.
      const double free[3] = {m_dof_bc[3 * i] < 0 ? 1.0 : 0.0, m_dof_bc[3 * i + 1] < 0 ? 1.0 : 0.0,
                              m_dof_bc[3 * i + 2] < 0 ? 1.0 : 0.0};
      if (free[0] + free[1] + free[2] == 0.0) continue;
      const double m = m_mass[i], im = m_inv_mass[i];
      const double vo[3] = {m_vx[i], m_vy[i], m_vz[i]};
      double fi[3] = {m_fx[i], m_fy[i], m_fz[i]};
      double v[3], x[3];
      for (int d = 0; d < 3; ++d) v[d] = vo[d] + dt_avg * fi[d] * im;
      const double xo[3] = {m_x[i], m_y[i], m_z[i]};
      for (int d = 0; d < 3; ++d) x[d] = xo[d] + dt_new * v[d];
      for (std::size_t k = 0; k < nt; ++k) {
        const double* u = &m_tool_offset[3 * k];
        const double* vt = &m_tool_velocity[3 * k];
        const bool meshed = m_tools[k].spec().shape == ToolShape::mesh;
        double& margin = m_contact_margin[static_cast<std::size_t>(s) * nt + k];
        if (meshed && !measure) {
          // Relative motion bound of this step; skip the search while the node stays clear.
          const double travel = dt_new * (std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]) +
                                          std::sqrt(vt[0] * vt[0] + vt[1] * vt[1] + vt[2] * vt[2]));
          if (margin > travel) {
            margin -= travel;
            if (coupled) {  // clear by at least the margin: a bound the column solve may need to refine
              const std::size_t r = static_cast<std::size_t>(s) * nt + k;
              m_ct_kind[r] = 2;
              m_ct_alpha[r] = -margin / (dt_new * dt_avg);
            }
            continue;
          }
        }
        if (measure) {  // penetration of the current state x^n (reported)
          const double p0[3] = {xo[0] - u[0], xo[1] - u[1], xo[2] - u[2]};
          double n0[3];
          std::int32_t hint0 = m_contact_tri[static_cast<std::size_t>(s) * nt + k];
          const double d0 = m_tools[k].signed_distance(p0, n0, &hint0);
          if (-d0 > pen_loc) pen_loc = -d0;
        }
        // Predicted position relative to the tool at t + dt.
        const double p[3] = {x[0] - u[0] - dt_new * vt[0], x[1] - u[1] - dt_new * vt[1], x[2] - u[2] - dt_new * vt[2]};
        double n[3];
        const double d = m_tools[k].signed_distance(p, n, &m_contact_tri[static_cast<std::size_t>(s) * nt + k]);
        if (meshed) margin = std::isfinite(d) ? std::max(d, 0.0) : m_contact_band;
        if (coupled) {  // recorded for the column solve, penetrating or not
          const std::size_t r = static_cast<std::size_t>(s) * nt + k;
          if (std::isfinite(d)) {
            m_ct_kind[r] = 1;
            m_ct_alpha[r] = -d / (dt_new * dt_avg);
            for (int c = 0; c < 3; ++c) m_ct_n[3 * r + c] = free[c] * n[c];
          }
          continue;
        }
        if (!(d < 0.0)) continue;
        // Hard (kinematic) contact: the normal velocity change that puts the node back on the
        // surface at the end of the step; tension is never applied (only d < 0 acts).
        double dv[3] = {-d / dt_new * n[0], -d / dt_new * n[1], -d / dt_new * n[2]};
        const double mu = m_tools[k].spec().friction;
        if (mu > 0.0) {
          // Coulomb: the tangential velocity relative to the tool drops by at most mu |dv_n|.
          double rel[3];
          for (int c = 0; c < 3; ++c) rel[c] = v[c] + dv[c] - vt[c];
          const double rn = rel[0] * n[0] + rel[1] * n[1] + rel[2] * n[2];
          double tan[3] = {rel[0] - rn * n[0], rel[1] - rn * n[1], rel[2] - rn * n[2]};
          const double tl = std::sqrt(tan[0] * tan[0] + tan[1] * tan[1] + tan[2] * tan[2]);
          const double dvn = -d / dt_new;
          if (tl > 0.0) {
            const double r = std::min(1.0, mu * dvn / tl);
            for (int c = 0; c < 3; ++c) dv[c] -= r * tan[c];
          }
        }
        double fc[3];
        for (int c = 0; c < 3; ++c) {
          dv[c] *= free[c];
          fc[c] = m * dv[c] / dt_avg;  // contact force on the node, N
          v[c] += dv[c];
          x[c] += dt_new * dv[c];
          fi[c] += fc[c];
          f_loc[3 * k + c] -= fc[c];
        }
        m_contact_force[i] += std::abs(fc[0] * n[0] + fc[1] * n[1] + fc[2] * n[2]);
        for (int c = 0; c < 3; ++c) w_loc += fc[c] * (0.5 * dt_old * vo[c] + 0.5 * dt_new * v[c]);
      }
      m_fx[i] = fi[0];
      m_fy[i] = fi[1];
      m_fz[i] = fi[2];
    }
#pragma omp critical(lamiflow_contact)
    {
      for (std::size_t c = 0; c < 3 * nt; ++c) force[c] += f_loc[c];
      work += w_loc;
      pen = std::max(pen, pen_loc);
    }
  }
  if (!m_rho_in.empty()) contact_columns(dt_old, dt_new, force, work);
  std::copy(force, force + 3 * nt, m_tool_force.begin());
  m_w_ext += work;  // the tools' work on the charge is external work
  if (measure) m_max_penetration = pen;
  m_contact_seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void Simulation::contact_columns(double dt_old, double dt_new, double* tool_force, double& work) {
  // Hard contact of the coupled columns (selective mass scaling): the normal forces that keep
  // every surface node of a column out of the tools, through the column's mass matrix
  // (solve_column_contacts: a push on one node moves its column, and may press another node
  // of the column into a tool, so every surface node of the column takes part). Forces are
  // applied as lumped-equivalent forces m_i Delta a_i.
  const std::size_t nt = m_tools.size();
  const double dt_avg = 0.5 * (dt_old + dt_new);
  const double to_acc = 1.0 / (dt_new * dt_avg);  // a distance (mm) as an acceleration change
  const double tol = 1e-10 * to_acc;              // 1e-10 mm of penetration
  const auto ncols = static_cast<std::int64_t>(m_ct_cols.size());
  constexpr int MAX_C = static_cast<int>(MAX_COLUMN_CONTACTS);
  double* const F[3] = {m_fx.data(), m_fy.data(), m_fz.data()};
#pragma omp parallel if (m_parallel)
  {
    double f_loc[3 * MAX_TOOLS] = {};
    double w_loc = 0.0;
    ColumnContact cs[MAX_C];
    std::size_t pending[MAX_C];
#pragma omp for schedule(static)
    for (std::int64_t j = 0; j < ncols; ++j) {
      const auto col = static_cast<std::size_t>(m_ct_cols[j]);
      if (m_columns.inv_q[col] == 0.0) continue;
      int nc = 0, np = 0;
      bool any = false;
      for (std::int32_t q = m_ct_col_start[j]; q < m_ct_col_start[j + 1]; ++q) {
        const std::int32_t sidx = m_ct_col_surf[q];
        for (std::size_t k = 0; k < nt; ++k) {
          const std::size_t r = static_cast<std::size_t>(sidx) * nt + k;
          if (m_ct_kind[r] == 2 && np < MAX_C) pending[np++] = r;
          if (m_ct_kind[r] != 1 || nc >= MAX_C) continue;
          const double* nn = &m_ct_n[3 * r];
          if (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2] < 1e-12) continue;
          cs[nc++] = ColumnContact{m_columns.slot_of[m_surface_nodes[sidx]], sidx, static_cast<std::int32_t>(k),
                                   {nn[0], nn[1], nn[2]}, m_ct_alpha[r], 0.0, false};
          any = any || m_ct_alpha[r] > 0.0;
        }
      }
      if (!any) continue;  // nothing penetrates: the column moves as predicted
      double sq[3];
      solve_column_contacts(m_columns, col, m_mass, std::span<ColumnContact>(cs, static_cast<std::size_t>(nc)), tol, sq);
      // A node searched only up to its margin: searched now if the column's motion may take it
      // past that margin, and the column solved again with its condition.
      for (bool again = true; again;) {
        again = false;
        for (int q = 0; q < np; ++q) {
          const std::size_t r = pending[q];
          if (r == static_cast<std::size_t>(-1)) continue;
          const auto sidx = static_cast<std::int32_t>(r / nt);
          const std::size_t k = r % nt;
          const std::int32_t i = m_surface_nodes[sidx], p = m_columns.slot_of[i];
          double da[3];
          column_contact_acceleration(m_columns, m_mass, std::span<const ColumnContact>(cs, static_cast<std::size_t>(nc)), sq, p, da);
          if (std::sqrt(da[0] * da[0] + da[1] * da[1] + da[2] * da[2]) <= -m_ct_alpha[r]) continue;
          pending[q] = static_cast<std::size_t>(-1);
          const double* u = &m_tool_offset[3 * k];
          const double* vt = &m_tool_velocity[3 * k];
          const double xo[3] = {m_x[i], m_y[i], m_z[i]}, vo[3] = {m_vx[i], m_vy[i], m_vz[i]};
          double pp[3], n[3];
          for (int c = 0; c < 3; ++c) pp[c] = xo[c] + dt_new * (vo[c] + dt_avg * F[c][i] * m_inv_mass[i]) - u[c] - dt_new * vt[c];
          const double d = m_tools[k].signed_distance(pp, n, &m_contact_tri[r]);
          if (!std::isfinite(d) || nc >= MAX_C) continue;
          const std::uint8_t fd = m_columns.free_dirs[col];
          cs[nc++] = ColumnContact{p, sidx, static_cast<std::int32_t>(k),
                                   {(fd & 1u) ? n[0] : 0.0, (fd & 2u) ? n[1] : 0.0, (fd & 4u) ? n[2] : 0.0},
                                   -d * to_acc, 0.0, false};
          const double* nn = cs[nc - 1].nt;
          if (nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2] < 1e-12) {
            --nc;
            continue;
          }
          again = true;
        }
        if (again)
          solve_column_contacts(m_columns, col, m_mass, std::span<ColumnContact>(cs, static_cast<std::size_t>(nc)), tol, sq);
      }
      const std::span<const ColumnContact> sol(cs, static_cast<std::size_t>(nc));
      // Velocities before the forces change (for the work), then the lumped-equivalent forces.
      for (std::int32_t p = m_columns.start[col]; p < m_columns.start[col + 1]; ++p) {
        const std::int32_t i = m_columns.nodes[p];
        double da[3];
        column_contact_acceleration(m_columns, m_mass, sol, sq, p, da);
        for (int c = 0; c < 3; ++c) F[c][i] += m_mass[i] * da[c];
      }
      // Unsearched margins shrink by the extra travel of the column's motion; a node on a tool
      // is searched again next step.
      for (std::int32_t q = m_ct_col_start[j]; q < m_ct_col_start[j + 1]; ++q) {
        const std::int32_t sidx = m_ct_col_surf[q];
        const std::int32_t p = m_columns.slot_of[m_surface_nodes[sidx]];
        double da[3];
        column_contact_acceleration(m_columns, m_mass, sol, sq, p, da);
        const double extra = dt_new * dt_avg * std::sqrt(da[0] * da[0] + da[1] * da[1] + da[2] * da[2]);
        for (std::size_t k = 0; k < nt; ++k) m_contact_margin[static_cast<std::size_t>(sidx) * nt + k] -= extra;
      }
      // Contact force on the tools, the pressure field and the work, with the final velocities.
      for (const ColumnContact& k : sol) {
        if (!k.active || !(k.lambda > 0.0)) continue;
        const std::int32_t i = m_columns.nodes[k.slot];
        const double vo[3] = {m_vx[i], m_vy[i], m_vz[i]};
        double pw = 0.0, nn = 0.0;
        for (int c = 0; c < 3; ++c) {
          const double fc = k.lambda * k.nt[c];
          const double v = vo[c] + dt_avg * F[c][i] * m_inv_mass[i];
          f_loc[3 * k.tool + c] -= fc;
          pw += fc * (0.5 * dt_old * vo[c] + 0.5 * dt_new * v);
          nn += k.nt[c] * k.nt[c];
        }
        w_loc += pw;
        m_contact_force[i] += k.lambda * nn;
      }
    }
#pragma omp critical(lamiflow_contact_columns)
    {
      for (std::size_t c = 0; c < 3 * nt; ++c) tool_force[c] += f_loc[c];
      work += w_loc;
    }
  }
}

std::vector<double> Simulation::contact_pressure() const {
  std::vector<double> area(n_nodes(), 0.0), p(n_nodes(), 0.0);
  for (const auto& f : m_boundary_faces) {
    const double d1[3] = {m_x[f[2]] - m_x[f[0]], m_y[f[2]] - m_y[f[0]], m_z[f[2]] - m_z[f[0]]};
    const double d2[3] = {m_x[f[3]] - m_x[f[1]], m_y[f[3]] - m_y[f[1]], m_z[f[3]] - m_z[f[1]]};
    const double c[3] = {d1[1] * d2[2] - d1[2] * d2[1], d1[2] * d2[0] - d1[0] * d2[2], d1[0] * d2[1] - d1[1] * d2[0]};
    const double a = 0.5 * std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    for (std::int32_t n : f) area[n] += 0.25 * a;
  }
  for (std::size_t i = 0; i < n_nodes(); ++i) p[i] = area[i] > 0.0 ? m_contact_force[i] / area[i] : 0.0;
  return p;
}

}  // namespace lamiflow
