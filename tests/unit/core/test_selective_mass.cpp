/// Selective mass scaling per node column (core/time/selective_mass.hpp): the O(n) solve
/// against the column's dense mass matrix, the translation it leaves alone, its kinetic energy,
/// the column build, and the contact complementarity solve against the conditions it must meet.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "core/time/selective_mass.hpp"

namespace lamiflow {
namespace {

/// Round-off of an O(n) solve with mass ratios up to 1e3 against an Eigen LU: 1e-12 relative.
constexpr double TOL_SOLVE = 1e-12;

/// A stack of `layers` hexahedra over a 2 x 1 patch (2 elements per layer, 6 columns).
std::vector<std::int32_t> stack_mesh(int layers, std::size_t& n_nodes) {
  // Nodes: level k (0..layers) has 6 nodes (3 x 2 grid): id = 6 k + (x + 3 y).
  n_nodes = 6 * static_cast<std::size_t>(layers + 1);
  std::vector<std::int32_t> conn;
  for (int k = 0; k < layers; ++k)
    for (int ex = 0; ex < 2; ++ex) {
      const int b = 6 * k, t = 6 * (k + 1);
      const int q[4] = {ex, ex + 1, ex + 4, ex + 3};
      for (int a = 0; a < 4; ++a) conn.push_back(b + q[a]);
      for (int a = 0; a < 4; ++a) conn.push_back(t + q[a]);
    }
  return conn;
}

Eigen::MatrixXd column_matrix(const MassColumns& c, std::size_t col, const std::vector<double>& m) {
  const int n = c.start[col + 1] - c.start[col];
  Eigen::MatrixXd M = Eigen::MatrixXd::Zero(n, n);
  double bs = 0.0;
  for (int p = 0; p < n; ++p) bs += c.b[c.start[col] + p];
  for (int p = 0; p < n; ++p) {
    const double bp = c.b[c.start[col] + p];
    M(p, p) += m[c.nodes[c.start[col] + p]] + bp;
    for (int q = 0; q < n; ++q) M(p, q) -= bp * c.b[c.start[col] + q] / bs;
  }
  return M;
}

TEST(SelectiveMass, ColumnsFollowTheZetaEdges) {
  std::size_t nn = 0;
  const auto conn = stack_mesh(3, nn);
  std::vector<std::int32_t> bc(3 * nn, -1);
  const MassColumns c = build_mass_columns(conn, nn, bc);
  ASSERT_EQ(c.size(), 6u);
  for (std::size_t col = 0; col < 6; ++col) {
    ASSERT_EQ(c.start[col + 1] - c.start[col], 4);
    const std::int32_t base = c.nodes[c.start[col]];
    for (int p = 0; p < 4; ++p) EXPECT_EQ(c.nodes[c.start[col] + p], base + 6 * p);
    EXPECT_EQ(c.free_dirs[col], 7);
  }
  // A support under the bottom face only (z prescribed on level 0, free above): such columns
  // are left lumped; a symmetry plane on a whole column keeps it, without that direction.
  for (int i = 0; i < 6; ++i) bc[3 * i + 2] = 0;
  for (int k = 0; k < 4; ++k) bc[3 * (6 * k + 0) + 0] = 1;  // x fixed on the column of node 0
  const MassColumns d = build_mass_columns(conn, nn, bc);
  EXPECT_EQ(d.size(), 0u);
  for (int i = 0; i < 6; ++i) bc[3 * i + 2] = -1;
  const MassColumns e = build_mass_columns(conn, nn, bc);
  ASSERT_EQ(e.size(), 6u);
  EXPECT_EQ(e.free_dirs[e.column_of[0]], 6);
  EXPECT_EQ(e.free_dirs[e.column_of[1]], 7);
  // Too long: more nodes than max_nodes.
  EXPECT_EQ(build_mass_columns(conn, nn, std::vector<std::int32_t>(3 * nn, -1), 3).size(), 0u);
}

TEST(SelectiveMass, LumpedEquivalentForcesSolveTheColumnMassMatrix) {
  std::size_t nn = 0;
  const auto conn = stack_mesh(4, nn);
  const std::vector<std::int32_t> bc(3 * nn, -1);
  MassColumns c = build_mass_columns(conn, nn, bc);
  std::mt19937 gen(7);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<double> mt(nn), mf(nn), f0[3];
  for (std::size_t i = 0; i < nn; ++i) {
    mt[i] = 1e-6 * (0.5 + u(gen));
    mf[i] = mt[i] * (1.0 + 1e3 * u(gen));  // relative masses up to 1000 x the translational
  }
  set_column_masses(c, mt, mf);
  for (auto& f : f0) {
    f.resize(nn);
    for (double& x : f) x = u(gen) - 0.5;
  }
  std::vector<double> f1[3] = {f0[0], f0[1], f0[2]};
  double* fp[3] = {f1[0].data(), f1[1].data(), f1[2].data()};
  to_lumped_equivalent_forces(c, mt, fp, false);
  for (std::size_t col = 0; col < c.size(); ++col) {
    ASSERT_GT(c.inv_q[col], 0.0);
    const Eigen::MatrixXd M = column_matrix(c, col, mt);
    const int n = static_cast<int>(M.rows());
    // Translation sees only the translational masses: M 1 = m.
    const Eigen::VectorXd m1 = M * Eigen::VectorXd::Ones(n);
    for (int p = 0; p < n; ++p) EXPECT_NEAR(m1(p), mt[c.nodes[c.start[col] + p]], TOL_SOLVE * mf[c.nodes[c.start[col] + p]]);
    for (int k = 0; k < 3; ++k) {
      Eigen::VectorXd f(n), a(n);
      for (int p = 0; p < n; ++p) {
        const std::int32_t i = c.nodes[c.start[col] + p];
        f(p) = f0[k][i];
        a(p) = f1[k][i] / mt[i];  // the solver's a = f~ / m
      }
      const Eigen::VectorXd ref = M.lu().solve(f);
      EXPECT_LE((a - ref).norm(), TOL_SOLVE * 1e3 * ref.norm());  // ref is O(1e6): compare relative
      EXPECT_LE((M * a - f).norm(), TOL_SOLVE * 1e3 * f.norm());
      // Momentum: the column sum of the forces is unchanged.
      double s0 = 0.0, s1 = 0.0;
      for (int p = 0; p < n; ++p) {
        s0 += f0[k][c.nodes[c.start[col] + p]];
        s1 += f1[k][c.nodes[c.start[col] + p]];
      }
      EXPECT_NEAR(s1, s0, 1e-13);
    }
  }
  // Kinetic energy of the relative masses: 1/2 v^T (M - D) v.
  std::vector<double> v[3];
  for (auto& x : v) {
    x.resize(nn);
    for (double& y : x) y = u(gen) - 0.5;
  }
  const double* vp[3] = {v[0].data(), v[1].data(), v[2].data()};
  double ref = 0.0;
  for (std::size_t col = 0; col < c.size(); ++col) {
    Eigen::MatrixXd R = column_matrix(c, col, mt);
    const int n = static_cast<int>(R.rows());
    for (int p = 0; p < n; ++p) R(p, p) -= mt[c.nodes[c.start[col] + p]];
    for (int k = 0; k < 3; ++k) {
      Eigen::VectorXd vv(n);
      for (int p = 0; p < n; ++p) vv(p) = v[k][c.nodes[c.start[col] + p]];
      ref += 0.5 * vv.dot(R * vv);
    }
  }
  EXPECT_NEAR(relative_kinetic_energy(c, vp), ref, 1e-12 * ref);
  EXPECT_GT(ref, 0.0);
}

TEST(SelectiveMass, ContactSolveMeetsEveryConditionWithoutPulling) {
  // Random columns of 5 nodes with 1-5 conditions on random nodes (random normals, several
  // per node at times; penetrating and clear nodes). The solution must be the complementarity
  // solution:
  // lambda >= 0, every condition met, equality where lambda > 0, and the accelerations equal
  // M^-1 of the contact forces (dense solve).
  std::size_t nn = 0;
  const auto conn = stack_mesh(4, nn);
  MassColumns c = build_mass_columns(conn, nn, std::vector<std::int32_t>(3 * nn, -1));
  std::mt19937 gen(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  int n_active_cases = 0, n_released = 0;
  for (int trial = 0; trial < 400; ++trial) {
    std::vector<double> mt(nn), mf(nn);
    for (std::size_t i = 0; i < nn; ++i) {
      mt[i] = 0.5 + u(gen);
      mf[i] = mt[i] * (1.0 + 50.0 * u(gen));
    }
    set_column_masses(c, mt, mf);
    const std::size_t col = trial % c.size();
    const int n = c.start[col + 1] - c.start[col];
    const int nc = 1 + trial % 5;
    std::vector<ColumnContact> cs;
    for (int q = 0; q < nc; ++q) {
      ColumnContact k{};
      k.slot = c.start[col] + static_cast<std::int32_t>(u(gen) * n) % n;
      double nrm = 0.0;
      for (double& x : k.nt) {
        x = u(gen) - 0.5;
        nrm += x * x;
      }
      for (double& x : k.nt) x /= std::sqrt(nrm);
      if (q % 2) for (double& x : k.nt) x = -x * (0.5 + 0.5 * u(gen));  // also not unit: a masked normal
      cs.push_back(k);
    }
    // Conditions built around a known solution lambda* >= 0 (about half of them zero, those
    // with a random clearance), so that a solution exists: alpha = nt . M^-1 F(lambda*) / |nt|^2
    // minus the clearance.
    {
      const Eigen::MatrixXd M0 = column_matrix(c, col, mt);
      Eigen::MatrixXd F0 = Eigen::MatrixXd::Zero(n, 3);
      std::vector<double> lam(cs.size());
      for (std::size_t q = 0; q < cs.size(); ++q) {
        lam[q] = u(gen) < 0.5 ? 0.0 : 2.0 * u(gen);
        for (int d = 0; d < 3; ++d) F0(cs[q].slot - c.start[col], d) += lam[q] * cs[q].nt[d];
      }
      const Eigen::MatrixXd A0 = M0.lu().solve(F0);
      for (std::size_t q = 0; q < cs.size(); ++q) {
        ColumnContact& k = cs[q];
        const int p = k.slot - c.start[col];
        const double n2 = k.nt[0] * k.nt[0] + k.nt[1] * k.nt[1] + k.nt[2] * k.nt[2];
        k.alpha = (k.nt[0] * A0(p, 0) + k.nt[1] * A0(p, 1) + k.nt[2] * A0(p, 2)) / n2 - (lam[q] > 0.0 ? 0.0 : u(gen));
      }
    }
    double sq[3];
    solve_column_contacts(c, col, mt, cs, 1e-12, sq);
    // Dense reference of the accelerations from the forces found.
    const Eigen::MatrixXd M = column_matrix(c, col, mt);
    Eigen::MatrixXd Fm = Eigen::MatrixXd::Zero(n, 3);
    for (const auto& k : cs)
      for (int d = 0; d < 3; ++d) Fm(k.slot - c.start[col], d) += k.lambda * k.nt[d];
    const Eigen::MatrixXd A = M.lu().solve(Fm);
    // Round-off scale: the forces' own size over the smallest mass (several conditions on one
    // node with nearly opposite normals, a pinched node, cancel large forces).
    double fsum = 0.0;
    for (const auto& k : cs) fsum += std::abs(k.lambda) * std::sqrt(k.nt[0] * k.nt[0] + k.nt[1] * k.nt[1] + k.nt[2] * k.nt[2]);
    const double scale = 1.0 + A.norm() + fsum / 0.5;
    for (int p = 0; p < n; ++p) {
      double da[3];
      column_contact_acceleration(c, mt, cs, sq, c.start[col] + p, da);
      for (int d = 0; d < 3; ++d) EXPECT_NEAR(da[d], A(p, d), 1e-10 * scale) << "trial " << trial;
    }
    for (const auto& k : cs) {
      EXPECT_GE(k.lambda, 0.0);
      const int p = k.slot - c.start[col];
      const double n2 = k.nt[0] * k.nt[0] + k.nt[1] * k.nt[1] + k.nt[2] * k.nt[2];
      const double g = k.nt[0] * A(p, 0) + k.nt[1] * A(p, 1) + k.nt[2] * A(p, 2) - k.alpha * n2;
      EXPECT_GE(g, -1e-9) << "trial " << trial;  // met
      if (k.lambda > 0.0) {
        EXPECT_NEAR(g, 0.0, 1e-9) << "trial " << trial;  // active: exactly on the tool
        ++n_active_cases;
      }
      if (k.alpha > 0.0 && k.lambda == 0.0) ++n_released;
    }
  }
  // The random set exercises both branches: pushes, and penetrating nodes that another push
  // carries out of the tool (released).
  EXPECT_GT(n_active_cases, 200);
  EXPECT_GT(n_released, 5);
}

}  // namespace
}  // namespace lamiflow
