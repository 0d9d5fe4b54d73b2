#include "core/time/selective_mass.hpp"

#include <algorithm>
#include <cmath>

namespace lamiflow {

MassColumns build_mass_columns(std::span<const std::int32_t> conn, std::size_t n_nodes,
                               std::span<const std::int32_t> dof_bc, int max_nodes) {
  const std::size_t ne = conn.size() / 8;
  std::vector<std::int32_t> up(n_nodes, -1), down(n_nodes, -1);
  std::vector<char> bad(n_nodes, 0);
  for (std::size_t e = 0; e < ne; ++e)
    for (int a = 0; a < 4; ++a) {
      const std::int32_t lo = conn[8 * e + a], hi = conn[8 * e + a + 4];
      if (up[lo] < 0) up[lo] = hi;
      else if (up[lo] != hi) bad[lo] = 1;
      if (down[hi] < 0) down[hi] = lo;
      else if (down[hi] != lo) bad[hi] = 1;
    }
  MassColumns c;
  c.start.push_back(0);
  c.column_of.assign(n_nodes, -1);
  c.slot_of.assign(n_nodes, -1);
  std::vector<char> seen(n_nodes, 0);
  std::vector<std::int32_t> chain;
  for (std::size_t s = 0; s < n_nodes; ++s) {
    if (down[s] >= 0 || seen[s]) continue;
    chain.clear();
    bool ok = true;
    for (std::int32_t i = static_cast<std::int32_t>(s); i >= 0; i = up[i]) {
      if (seen[i] || static_cast<int>(chain.size()) >= max_nodes) {  // a cycle, or too long
        ok = false;
        break;
      }
      seen[i] = 1;
      chain.push_back(i);
      ok = ok && !bad[i];
    }
    if (!ok || chain.size() < 2) continue;
    std::uint8_t dirs = 0;
    for (int k = 0; k < 3 && ok; ++k) {
      int n_free = 0;
      for (const std::int32_t i : chain) n_free += dof_bc[3 * static_cast<std::size_t>(i) + k] < 0 ? 1 : 0;
      if (n_free == static_cast<int>(chain.size())) dirs |= static_cast<std::uint8_t>(1u << k);
      else if (n_free != 0) ok = false;  // mixed: prescribed on some nodes, free on others
    }
    if (!ok || dirs == 0) continue;
    const auto col = static_cast<std::int32_t>(c.free_dirs.size());
    for (const std::int32_t i : chain) {
      c.column_of[i] = col;
      c.slot_of[i] = static_cast<std::int32_t>(c.nodes.size());
      c.nodes.push_back(i);
    }
    c.start.push_back(static_cast<std::int32_t>(c.nodes.size()));
    c.free_dirs.push_back(dirs);
  }
  c.b.assign(c.nodes.size(), 0.0);
  c.g.assign(c.nodes.size(), 0.0);
  c.inv_q.assign(c.free_dirs.size(), 0.0);
  return c;
}

void set_column_masses(MassColumns& c, std::span<const double> m_trans, std::span<const double> m_full) {
  for (std::size_t col = 0; col < c.size(); ++col) {
    double q = 0.0, msum = 0.0;
    for (std::int32_t p = c.start[col]; p < c.start[col + 1]; ++p) {
      const std::int32_t i = c.nodes[p];
      const double m = m_trans[i], b = std::max(0.0, m_full[i] - m);
      c.b[p] = b;
      c.g[p] = b / (m + b);
      q += b * m / (m + b);
      msum += m;
    }
    // A column with (almost) no relative mass is lumped: its masses already are m_full.
    const bool coupled = q > 1e-12 * msum;
    c.inv_q[col] = coupled ? 1.0 / q : 0.0;
    if (!coupled)
      for (std::int32_t p = c.start[col]; p < c.start[col + 1]; ++p) c.b[p] = c.g[p] = 0.0;
  }
}

void to_lumped_equivalent_forces(const MassColumns& c, std::span<const double> mass, double* const f[3],
                                 bool parallel) {
  const auto nc = static_cast<std::int64_t>(c.size());
#pragma omp parallel for schedule(static) if (parallel)
  for (std::int64_t col = 0; col < nc; ++col) {
    const double iq = c.inv_q[col];
    if (iq == 0.0) continue;
    const std::int32_t p0 = c.start[col], p1 = c.start[col + 1];
    for (int k = 0; k < 3; ++k) {
      if (!(c.free_dirs[col] & (1u << k))) continue;
      double* fk = f[k];
      double s = 0.0;
      for (std::int32_t p = p0; p < p1; ++p) s += c.g[p] * fk[c.nodes[p]];
      const double lam = s * iq;
      // m_i a_i = m_i (f_i + b_i lambda) / (m_i + b_i) = (1 - g_i) f_i + g_i m_i lambda
      for (std::int32_t p = p0; p < p1; ++p) {
        const std::int32_t i = c.nodes[p];
        fk[i] = (1.0 - c.g[p]) * fk[i] + c.g[p] * mass[i] * lam;
      }
    }
  }
}

double relative_kinetic_energy(const MassColumns& c, const double* const v[3]) {
  double ke = 0.0;
  for (std::size_t col = 0; col < c.size(); ++col) {
    if (c.inv_q[col] == 0.0) continue;
    const std::int32_t p0 = c.start[col], p1 = c.start[col + 1];
    double bs = 0.0;
    for (std::int32_t p = p0; p < p1; ++p) bs += c.b[p];
    for (int k = 0; k < 3; ++k) {
      if (!(c.free_dirs[col] & (1u << k))) continue;
      double bv = 0.0;
      for (std::int32_t p = p0; p < p1; ++p) bv += c.b[p] * v[k][c.nodes[p]];
      const double mean = bv / bs;
      for (std::int32_t p = p0; p < p1; ++p) {
        const double r = v[k][c.nodes[p]] - mean;
        ke += 0.5 * c.b[p] * r * r;
      }
    }
  }
  return ke;
}


void column_contact_acceleration(const MassColumns& c, std::span<const double> mass,
                                 std::span<const ColumnContact> contacts, const double sq[3],
                                 std::int32_t slot, double da[3]) {
  const double g = c.g[slot];
  for (int i = 0; i < 3; ++i) da[i] = g * sq[i];
  const double mb = mass[c.nodes[slot]] + c.b[slot];
  for (const ColumnContact& k : contacts)
    if (k.active && k.slot == slot)
      for (int i = 0; i < 3; ++i) da[i] += k.lambda * k.nt[i] / mb;
}

void solve_column_contacts(const MassColumns& c, std::size_t col, std::span<const double> mass,
                           std::span<ColumnContact> contacts, double tol, double sq[3]) {
  // Delassus matrix of the conditions, G_ij = (M^-1)_{p_i p_j} nt_i . nt_j with
  // (M^-1)_pq = delta_pq / (m_p + b_p) + g_p g_q / Q (Sherman-Morrison); nodes with two
  // conditions (two tools) are coupled through the first term.
  constexpr std::size_t N = MAX_COLUMN_CONTACTS;
  const std::size_t nc = std::min(contacts.size(), N);
  const double iq = c.inv_q[col];
  double G[N][N], rhs[N], n2[N];
  for (std::size_t i = 0; i < nc; ++i) {
    const ColumnContact& a = contacts[i];
    n2[i] = a.nt[0] * a.nt[0] + a.nt[1] * a.nt[1] + a.nt[2] * a.nt[2];
    rhs[i] = a.alpha * n2[i];
    for (std::size_t j = 0; j <= i; ++j) {
      const ColumnContact& b = contacts[j];
      const double minv = (a.slot == b.slot ? 1.0 / (mass[c.nodes[a.slot]] + c.b[a.slot]) : 0.0) +
                          c.g[a.slot] * c.g[b.slot] * iq;
      G[i][j] = G[j][i] = minv * (a.nt[0] * b.nt[0] + a.nt[1] * b.nt[1] + a.nt[2] * b.nt[2]);
    }
  }
  for (std::size_t i = 0; i < nc; ++i) contacts[i].active = contacts[i].active || contacts[i].alpha > 0.0;
  for (std::size_t i = nc; i < contacts.size(); ++i) contacts[i].active = false, contacts[i].lambda = 0.0;
  const std::size_t rounds = 4 * nc + 8;
  for (std::size_t round = 0; round < rounds; ++round) {
    // Cholesky of G on the active set (a tiny diagonal shift keeps two opposite conditions on
    // one node, a pinched node, solvable), then lambda_A = G_AA^-1 rhs_A.
    std::size_t act[N], na = 0;
    for (std::size_t i = 0; i < nc; ++i)
      if (contacts[i].active) act[na++] = i;
    double L[N][N], y[N];
    for (std::size_t i = 0; i < na; ++i) {
      for (std::size_t j = 0; j <= i; ++j) {
        double v = G[act[i]][act[j]];
        if (i == j) v *= 1.0 + 1e-12;
        for (std::size_t k = 0; k < j; ++k) v -= L[i][k] * L[j][k];
        L[i][j] = i == j ? std::sqrt(std::max(v, 1e-300)) : v / L[j][j];
      }
    }
    for (std::size_t i = 0; i < na; ++i) {
      double v = rhs[act[i]];
      for (std::size_t k = 0; k < i; ++k) v -= L[i][k] * y[k];
      y[i] = v / L[i][i];
    }
    for (std::size_t i = na; i-- > 0;) {
      double v = y[i];
      for (std::size_t k = i + 1; k < na; ++k) v -= L[k][i] * y[k];
      y[i] = v / L[i][i];
    }
    for (std::size_t i = 0; i < nc; ++i) contacts[i].lambda = 0.0;
    for (std::size_t i = 0; i < na; ++i) contacts[act[i]].lambda = y[i];
    ColumnContact* pull = nullptr;
    for (std::size_t i = 0; i < na; ++i)
      if (ColumnContact& k = contacts[act[i]]; k.lambda < 0.0 && (!pull || k.lambda < pull->lambda)) pull = &k;
    if (pull) {  // it would pull: released, the others solved again
      pull->active = false;
      pull->lambda = 0.0;
      continue;
    }
    ColumnContact* viol = nullptr;
    double worst = tol;
    for (std::size_t i = 0; i < nc; ++i) {
      if (contacts[i].active) continue;
      double v = rhs[i];
      for (std::size_t j = 0; j < na; ++j) v -= G[i][act[j]] * y[j];
      v /= std::sqrt(n2[i]);
      if (v > worst) {
        worst = v;
        viol = &contacts[i];
      }
    }
    if (!viol) break;
    viol->active = true;  // the column's motion would push this node into its tool
  }
  sq[0] = sq[1] = sq[2] = 0.0;
  for (std::size_t i = 0; i < nc; ++i) {
    const ColumnContact& k = contacts[i];
    if (!k.active) continue;
    for (int d = 0; d < 3; ++d) sq[d] += c.g[k.slot] * k.lambda * k.nt[d] * iq;
  }
}

}  // namespace lamiflow
