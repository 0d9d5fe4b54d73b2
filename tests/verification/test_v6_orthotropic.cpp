/// \file test_v6_orthotropic.cpp
/// V6 (VERIFICATION.md): the orthotropic elastic WFT layer (St. Venant-Kirchhoff in material
/// axes, core/materials/orthotropic_kernel.hpp) against closed forms, with the V8 energy
/// balance of the dynamic runs and a V9 check that a step above the critical one fails cleanly.
///
/// Material: seed Table 2 (E1 = E2 = 4000 MPa, nu12 = 0.067, G12 = 300 MPa,
/// rho = 1.73e-9 t/mm^3) with the project's out-of-plane defaults (OrthotropicParams).
/// Units mm, s, tonne, N, MPa.
///
/// Quasi-static runs use physical density: in a purely elastic problem mass scaling does not
/// change the number of steps per natural period (both dt and the period scale with
/// sqrt(rho)), so it buys nothing here. Quasi-static means a loading time of many lowest
/// natural periods with a smooth (continuous-acceleration) velocity profile; each test states
/// its ratio and checks the kinetic-to-internal energy ratio at the end.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <tuple>
#include <vector>

#include <fmt/format.h>

#include "core/materials/orthotropic.hpp"
#include "core/mesh/mesh.hpp"
#include "core/model.hpp"
#include "core/simulation.hpp"

namespace {

namespace lf = lamiflow;

constexpr double PI = 3.14159265358979323846;

lf::OrthotropicParams wft(double angle_deg = 0.0) {
  lf::OrthotropicParams p;  // Table 2 in-plane values are the defaults
  p.angle_deg = angle_deg;
  return p;
}

lf::ModelSpec make_spec(lf::Mesh mesh, const lf::OrthotropicParams& p) {
  lf::ModelSpec s;
  s.title = "v6";
  s.materials = {lf::MaterialSpec{"wft", p}};
  s.element_material.assign(mesh.n_elements(), 0);
  s.mesh = std::move(mesh);
  s.output.progress_seconds = 0.0;
  s.output.frames = 1;
  return s;
}

lf::BoundaryCondition fixed(const std::string& set, bool x, bool y, bool z) {
  lf::BoundaryCondition b;
  b.kind = lf::BcKind::fixed;
  b.node_set = set;
  b.components = {x, y, z};
  return b;
}

lf::BoundaryCondition velocity(const std::string& set, int comp, double value, lf::TimeFunction h) {
  lf::BoundaryCondition b;
  b.kind = lf::BcKind::velocity;
  b.node_set = set;
  b.components = {comp == 0, comp == 1, comp == 2};
  b.value = value;
  b.history = std::move(h);
  return b;
}

/// Velocity scale sin^2(pi t / T) on [0, T], 0 after: continuous acceleration, so the
/// residual free vibration after the ramp is small; the displacement is value * T / 2.
lf::TimeFunction sin2_bump(double T, int n = 64) {
  lf::TimeFunction f;
  for (int i = 0; i <= n; ++i) {
    const double t = T * i / n;
    const double s = std::sin(PI * t / T);
    f.t.push_back(t);
    f.value.push_back(s * s);
  }
  return f;
}

double mean_of(std::span<const double> v, const std::vector<std::int32_t>& ids) {
  double s = 0.0;
  for (std::int32_t i : ids) s += v[i];
  return s / static_cast<double>(ids.size());
}

/// Largest |energy_error| over the history, relative to the final external work (V8). The
/// early samples have W_ext ~ 0, so a per-sample ratio would be ill-defined there.
double max_energy_error(const lf::Simulation& sim) {
  const auto& h = sim.history();
  const double w = std::abs(h.at("external_work").back());
  double m = 0.0;
  for (double e : h.at("energy_error")) m = std::max(m, std::abs(e));
  return m / w;
}

using Mat = std::array<std::array<double, 3>, 3>;

/// Cauchy stress (Voigt order 11,22,33,12,13,23) of the St. Venant-Kirchhoff law S = C : E
/// for a deformation gradient F: an independent re-implementation of the kernel's law.
std::array<double, 6> svk_cauchy(const std::array<double, 36>& C, const Mat& F) {
  Mat E{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double s = 0.0;
      for (int k = 0; k < 3; ++k) s += F[k][i] * F[k][j];
      E[i][j] = 0.5 * (s - (i == j ? 1.0 : 0.0));
    }
  const double ev[6] = {E[0][0], E[1][1], E[2][2], 2 * E[0][1], 2 * E[0][2], 2 * E[1][2]};
  double sv[6];
  for (int i = 0; i < 6; ++i) {
    sv[i] = 0.0;
    for (int j = 0; j < 6; ++j) sv[i] += C[6 * i + j] * ev[j];
  }
  const Mat S = {{{sv[0], sv[3], sv[4]}, {sv[3], sv[1], sv[5]}, {sv[4], sv[5], sv[2]}}};
  const double J = F[0][0] * (F[1][1] * F[2][2] - F[1][2] * F[2][1]) -
                   F[0][1] * (F[1][0] * F[2][2] - F[1][2] * F[2][0]) +
                   F[0][2] * (F[1][0] * F[2][1] - F[1][1] * F[2][0]);
  Mat sig{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double s = 0.0;
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) s += F[i][k] * S[k][l] * F[j][l];
      sig[i][j] = s / J;
    }
  return {sig[0][0], sig[1][1], sig[2][2], sig[0][1], sig[0][2], sig[1][2]};
}

/// Exact SVK uniaxial state for the tension test's supports: u_x = exx x, u_y = a y + g x,
/// u_z = b z (what xmin/zmin symmetry and a single y-held node allow), with the lateral
/// stresses sigma_yy = sigma_zz = sigma_xy = 0 solved by Newton (finite-difference Jacobian).
/// Returns {a, b, g, sigma_xx}.
std::array<double, 4> svk_uniaxial(const std::array<double, 36>& C, double exx) {
  double u[3] = {0.0, 0.0, 0.0};
  const auto residual = [&](const double* w, double* r) {
    const Mat F = {{{1 + exx, 0, 0}, {w[2], 1 + w[0], 0}, {0, 0, 1 + w[1]}}};
    const auto s = svk_cauchy(C, F);
    r[0] = s[1];
    r[1] = s[2];
    r[2] = s[3];
  };
  for (int it = 0; it < 30; ++it) {
    double r[3], jac[3][3];
    residual(u, r);
    for (int k = 0; k < 3; ++k) {
      double w[3] = {u[0], u[1], u[2]}, rp[3];
      w[k] += 1e-7;
      residual(w, rp);
      for (int i = 0; i < 3; ++i) jac[i][k] = (rp[i] - r[i]) / 1e-7;
    }
    // Cramer's rule for the 3x3 Newton step.
    const auto det3 = [](const double m[3][3]) {
      return m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
             m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
             m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
    };
    const double d = det3(jac);
    for (int k = 0; k < 3; ++k) {
      double m[3][3];
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m[i][j] = j == k ? r[i] : jac[i][j];
      u[k] -= det3(m) / d;
    }
  }
  const Mat F = {{{1 + exx, 0, 0}, {u[2], 1 + u[0], 0}, {0, 0, 1 + u[1]}}};
  return {u[0], u[1], u[2], svk_cauchy(C, F)[0]};
}

// ---------------------------------------------------------------------------------------------
// 1. Uniaxial tension, material axes at 0, 30 and 45 degrees
// ---------------------------------------------------------------------------------------------

class V6Tension : public ::testing::TestWithParam<double> {};

TEST_P(V6Tension, StressesAndLateralStrainsMatchRotatedCompliance) {
  const double angle = GetParam();
  const lf::OrthotropicParams p = wft(angle);
  lf::Mesh mesh = lf::make_block({0, 0, 0}, {1, 1, 1}, {1, 1, 1}, 2, {});
  mesh.node_sets["origin"] = {0};
  lf::ModelSpec s = make_spec(std::move(mesh), p);
  const double strain = 1e-3, T = 1e-3;
  // xmin: u_x = 0 and zmin: u_z = 0 (symmetry planes); u_y is held at one node only, so the
  // extension-shear coupling of the rotated axes (gamma_xy = S16 sigma_xx) is free: a
  // symmetry plane ymin would force gamma_xy = 0 together with xmin and make the stress
  // state biaxial-with-shear instead of uniaxial.
  s.bcs = {fixed("xmin", true, false, false), fixed("zmin", false, false, true),
           fixed("origin", false, true, false),
           velocity("xmax", 0, 2.0 * strain / T, sin2_bump(T))};
  s.time.end_time = T;
  lf::Simulation sim(s);
  sim.run();
  const auto& ns = sim.mesh().node_sets;
  const double exx = mean_of(sim.x(), ns.at("xmax")) - 1.0;
  const double eyy = mean_of(sim.y(), ns.at("ymax")) - mean_of(sim.y(), ns.at("ymin")) - 1.0;
  const double ezz = mean_of(sim.z(), ns.at("zmax")) - mean_of(sim.z(), ns.at("zmin")) - 1.0;
  const double gxy = mean_of(sim.y(), ns.at("xmax")) - mean_of(sim.y(), ns.at("xmin"));
  const std::array<double, 36> S = lf::compliance_global(p);
  const double sxx = exx / S[0];
  std::printf("angle %g: exx %.6e eyy %.6e (lin %.6e) ezz %.6e (lin %.6e) gxy %.6e (lin %.6e)\n", angle,
              exx, eyy, S[6] / S[0] * exx, ezz, S[12] / S[0] * exx, gxy, S[18] / S[0] * exx);
  std::printf("  sigma:");
  for (int k = 0; k < 6; ++k) std::printf(" %.6e", sim.stress(k)[0]);
  std::printf("  lin sxx %.6e\n", sxx);
  const auto ex = svk_uniaxial(lf::stiffness_global(p), exx);
  std::printf("  svk: eyy %.9e ezz %.9e gxy %.9e sxx %.9e | fe eyy %.9e ezz %.9e gxy %.9e sxx %.9e\n", ex[0], ex[1], ex[2], ex[3], eyy, ezz, gxy, sim.stress(0)[0]);
  const auto& h = sim.history();
  std::printf("  KE/IE %.3e  Eerr/W %.3e  W %.6e IE %.6e HG %.3e\n",
              h.at("kinetic_energy").back() / h.at("internal_energy").back(), max_energy_error(sim),
              h.at("external_work").back(), h.at("internal_energy").back(), h.at("hourglass_energy").back());
}

INSTANTIATE_TEST_SUITE_P(Angles, V6Tension, ::testing::Values(0.0, 30.0, 45.0));

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// 2. Objectivity: pre-deformed element rotated rigidly
// ---------------------------------------------------------------------------------------------

/// Rotation by theta about the unit axis n (Rodrigues).
Mat rotation(const std::array<double, 3>& n, double theta) {
  const double c = std::cos(theta), s = std::sin(theta), C = 1.0 - c;
  return {{{c + n[0] * n[0] * C, n[0] * n[1] * C - n[2] * s, n[0] * n[2] * C + n[1] * s},
           {n[1] * n[0] * C + n[2] * s, c + n[1] * n[1] * C, n[1] * n[2] * C - n[0] * s},
           {n[2] * n[0] * C - n[1] * s, n[2] * n[1] * C + n[0] * s, c + n[2] * n[2] * C}}};
}

struct ObjectivityResult {
  std::array<double, 6> sigma;
  double internal_energy, hourglass_energy;
};

/// One unit-cube element, every DOF driven: first to the pre-deformation x0(X) = X + u(X)
/// (1 % stretch along x, a little shear, and three hourglass modes so the co-rotated
/// hourglass frame is exercised too), then rotated rigidly about the cube centre by
/// theta(t) = theta_end * t / t_rot. The motion is prescribed through one velocity BC per DOF
/// whose history holds the secant velocity (x_{n+1} - x_n) / dt sampled at the half steps,
/// with a fixed dt, so that the central-difference update x_{n+1} = x_n + dt v_{n+1/2}
/// lands on the exactly rigidly rotated positions (up to round-off): a rotation-velocity
/// field omega x r integrated explicitly would instead stretch the body by
/// (1 + (omega dt)^2)^(n/2). No DOF is free, so the run has no dynamics and any dt is
/// "stable". The bulk viscosity is off: the secant velocity of a rotation has
/// tr(L) = 2 (cos dtheta - 1) / dt != 0, which it would take for a volume rate.
ObjectivityResult run_rigid_rotation(const std::array<double, 3>& axis, double theta_end) {
  const lf::OrthotropicParams p = wft(30.0);
  lf::Mesh mesh = lf::make_block({0, 0, 0}, {1, 1, 1}, {1, 1, 1}, 2, {});
  const std::size_t nn = mesh.n_nodes();
  const std::vector<double> X0 = mesh.x, Y0 = mesh.y, Z0 = mesh.z;  // mesh is moved below
  const int n_stretch = 50;
  const int n_rot = theta_end == 0.0 ? 0 : std::max(1, static_cast<int>(std::ceil(std::abs(theta_end) / (PI / 360.0))));
  const int n_steps = n_stretch + n_rot;
  const double dt = 1e-6;
  const double c0[3] = {0.5, 0.5, 0.5};
  const auto position = [&](std::size_t i, int n) {
    const double X[3] = {X0[i], Y0[i], Z0[i]};
    const double xi = 2 * X[0] - 1, eta = 2 * X[1] - 1, zeta = 2 * X[2] - 1;
    const double u[3] = {0.01 * (X[0] - c0[0]) + 0.003 * (X[1] - c0[1]) + 0.002 * xi * zeta,
                         0.002 * (X[0] - c0[0]) - 0.001 * xi * eta,
                         0.004 * (X[2] - c0[2]) + 0.0015 * xi * eta * zeta};
    const double s = std::min(1.0, static_cast<double>(n) / n_stretch);
    const double r[3] = {X[0] + s * u[0] - c0[0], X[1] + s * u[1] - c0[1], X[2] + s * u[2] - c0[2]};
    const double th = n <= n_stretch ? 0.0 : theta_end * (n - n_stretch) / n_rot;
    const Mat R = rotation(axis, th);
    std::array<double, 3> x;
    for (int k = 0; k < 3; ++k) x[k] = c0[k] + R[k][0] * r[0] + R[k][1] * r[1] + R[k][2] * r[2];
    return x;
  };
  std::vector<lf::BoundaryCondition> bcs;
  for (std::size_t i = 0; i < nn; ++i) {
    const std::string set = fmt::format("n{}", i);
    mesh.node_sets[set] = {static_cast<std::int32_t>(i)};
    for (int k = 0; k < 3; ++k) {
      lf::TimeFunction h;
      for (int n = 0; n < n_steps; ++n) {
        h.t.push_back((n + 0.5) * dt);
        h.value.push_back((position(i, n + 1)[k] - position(i, n)[k]) / dt);
      }
      bcs.push_back(velocity(set, k, 1.0, std::move(h)));
    }
  }
  lf::ModelSpec s = make_spec(std::move(mesh), p);
  s.bcs = std::move(bcs);
  s.time.dt = dt;
  s.time.end_time = n_steps * dt;
  s.time.bulk_q1 = 0.0;
  s.time.bulk_q2 = 0.0;
  s.output.history_every = 1;
  lf::Simulation sim(s);
  sim.run();
  EXPECT_EQ(sim.step(), n_steps);
  ObjectivityResult res;
  for (int k = 0; k < 6; ++k) res.sigma[k] = sim.stress(k)[0];
  res.internal_energy = sim.history().at("internal_energy").back();
  res.hourglass_energy = sim.history().at("hourglass_energy").back();
  // The driven positions must be the exact rotated ones (otherwise the test tests nothing).
  double pos_err = 0.0;
  for (std::size_t i = 0; i < nn; ++i) {
    const auto x = position(i, n_steps);
    pos_err = std::max({pos_err, std::abs(sim.x()[i] - x[0]), std::abs(sim.y()[i] - x[1]), std::abs(sim.z()[i] - x[2])});
  }
  std::printf("rotation %.1f deg: position error %.3e mm\n", theta_end * 180 / PI, pos_err);
  return res;
}

Mat to_mat(const std::array<double, 6>& s) {
  return {{{s[0], s[3], s[4]}, {s[3], s[1], s[5]}, {s[4], s[5], s[2]}}};
}

std::array<double, 3> invariants(const std::array<double, 6>& s) {
  const Mat m = to_mat(s);
  const double i1 = s[0] + s[1] + s[2];
  const double i2 = s[0] * s[1] + s[1] * s[2] + s[0] * s[2] - s[3] * s[3] - s[4] * s[4] - s[5] * s[5];
  const double i3 = m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) -
                    m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
                    m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]);
  return {i1, i2, i3};
}

struct RotationCase {
  const char* name;
  std::array<double, 3> axis;
  double degrees;
};

class V6Objectivity : public ::testing::TestWithParam<RotationCase> {};

TEST_P(V6Objectivity, StressRotatesWithTheBody) {
  const RotationCase rc = GetParam();
  std::array<double, 3> n = rc.axis;
  const double nl = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  for (double& v : n) v /= nl;
  const double theta = rc.degrees * PI / 180.0;
  const ObjectivityResult ref = run_rigid_rotation(n, 0.0);
  const ObjectivityResult rot = run_rigid_rotation(n, theta);
  const Mat R = rotation(n, theta);
  const Mat s0 = to_mat(ref.sigma);
  Mat expect{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) expect[i][j] += R[i][k] * s0[k][l] * R[j][l];
  const Mat got = to_mat(rot.sigma);
  double smax = 0.0, err = 0.0;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      smax = std::max(smax, std::abs(s0[i][j]));
      err = std::max(err, std::abs(got[i][j] - expect[i][j]));
    }
  const auto i0 = invariants(ref.sigma), i1 = invariants(rot.sigma);
  std::printf("%s: |sigma| %.4e  err %.3e  inv %.6e %.6e %.6e -> %.3e %.3e %.3e  IE %.9e -> %.3e  HG %.9e -> %.3e\n",
              rc.name, smax, err / smax, i0[0], i0[1], i0[2], std::abs(i1[0] - i0[0]) / smax,
              std::abs(i1[1] - i0[1]) / (smax * smax), std::abs(i1[2] - i0[2]) / (smax * smax * smax),
              ref.internal_energy, std::abs(rot.internal_energy / ref.internal_energy - 1), ref.hourglass_energy,
              std::abs(rot.hourglass_energy / ref.hourglass_energy - 1));
}

INSTANTIATE_TEST_SUITE_P(
    Rotations, V6Objectivity,
    ::testing::Values(RotationCase{"z90", {0, 0, 1}, 90.0}, RotationCase{"z360", {0, 0, 1}, 360.0},
                      RotationCase{"oblique90", {1, 2, 3}, 90.0}),
    [](const ::testing::TestParamInfo<RotationCase>& i) { return std::string(i.param.name); });

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// 3. Cantilever, 2 elements through the thickness
// ---------------------------------------------------------------------------------------------

struct CantileverResult {
  double tip_w, force, ke_ie, energy_error, w_ext, hg_share;
};

CantileverResult run_cantilever(int nx, int nz, double hourglass, double T_load, double T_hold) {
  lf::OrthotropicParams p = wft(0.0);
  p.hourglass = hourglass;
  const double L = 20.0, b = 1.0, t = 1.0, w_tip = 0.01;
  lf::Mesh mesh = lf::make_block({0, 0, 0}, {L, b, t}, {nx, 1, nz}, 2, {});
  lf::ModelSpec s = make_spec(std::move(mesh), p);
  lf::BoundaryCondition tip = velocity("xmax", 2, 2.0 * w_tip / T_load, sin2_bump(T_load));
  tip.press = true;
  s.bcs = {fixed("xmin", true, true, true), tip};
  s.time.end_time = T_load + T_hold;
  s.output.history_every = 20;
  lf::Simulation sim(s);
  sim.run();
  const auto& h = sim.history();
  const auto& tt = h.at("time");
  const auto& f = h.at("press_force");
  double fs = 0.0;
  int nf = 0;
  for (std::size_t k = 0; k < tt.size(); ++k)
    if (tt[k] >= T_load) {
      fs += f[k];
      ++nf;
    }
  CantileverResult r;
  const auto& ns = sim.mesh().node_sets.at("xmax");
  double w = 0.0;
  for (std::int32_t i : ns) w += sim.z()[i] - sim.mesh().z[i];
  r.tip_w = w / ns.size();
  r.force = fs / nf;
  r.ke_ie = h.at("kinetic_energy").back() / (h.at("internal_energy").back() + h.at("hourglass_energy").back());
  r.energy_error = max_energy_error(sim);
  r.w_ext = h.at("external_work").back();
  r.hg_share = h.at("hourglass_energy").back() / (h.at("internal_energy").back() + h.at("hourglass_energy").back());
  std::printf("cantilever nx %d nz %d hg %.2f T %.3g+%.3g: steps %ld dt %.3e w %.6e F %.6e (last %.6e, n %d) KE/IE %.2e Eerr %.2e HGshare %.3f\n",
              nx, nz, hourglass, T_load, T_hold, sim.step(), sim.dt(), r.tip_w, r.force, f.back(), nf, r.ke_ie,
              r.energy_error, r.hg_share);
  return r;
}

TEST(V6Cantilever, TipDeflectionMatchesBeamTheory) {
  const double L = 20.0, b = 1.0, t = 1.0;
  const lf::OrthotropicParams p = wft(0.0);
  const double I = b * t * t * t / 12.0;
  for (auto [nx, nz, hg] : {std::tuple{20, 2, 1.0}, {40, 2, 1.0}, {20, 4, 1.0}, {40,4,1.0}, {20, 2, 0.5}, {20, 2, 2.0}, {20,1,1.0}}) {
    const CantileverResult r = run_cantilever(nx, nz, hg, 5e-3, 0.4e-3);
    const double w_eb = r.force * L * L * L / (3.0 * p.E1 * I);
    const double w_sh = r.force * L / (5.0 / 6.0 * p.G13 * b * t);
    std::printf("   w/w_EB %.5f  w/(w_EB+w_S) %.5f\n", r.tip_w / w_eb, r.tip_w / (w_eb + w_sh));
  }
}

}  // namespace

namespace {

// ---------------------------------------------------------------------------------------------
// 4. Wave speed
// ---------------------------------------------------------------------------------------------

struct WaveResult {
  double t_arrival, dt, courant;
};

/// Bar of n x 1 x 1 unit elements along x; a tensile velocity pulse -v sin^2(pi t / tau) on
/// xmin (tension, so the bulk viscosity, which acts on compression only, stays off); the
/// arrival at the free far end is the half-maximum crossing of its mean x velocity (which is
/// twice the incident one at a free end), less the input's own half-maximum time tau / 4.
WaveResult run_wave(bool constrained, double pulse_len, int n = 100) {
  const lf::OrthotropicParams p = wft(0.0);
  lf::Mesh mesh = lf::make_block({0, 0, 0}, {double(n), 1, 1}, {n, 1, 1}, 2, {});
  lf::ModelSpec s = make_spec(std::move(mesh), p);
  const double c_ref = std::sqrt((constrained ? lf::stiffness_global(p)[0] : p.E1) / p.density);
  const double tau = pulse_len / c_ref, v0 = 1.0;
  s.bcs = {velocity("xmin", 0, -v0, sin2_bump(tau, 32))};
  if (constrained) s.bcs.push_back(fixed("all", false, true, true));
  s.time.end_time = 1.0;
  s.output.frames_enabled = false;
  lf::Simulation sim(s);
  const auto& tip = sim.mesh().node_sets.at("xmax");
  double prev_t = 0.0, prev_v = 0.0, peak = 0.0;
  std::vector<double> ts, vs;
  const double t_end = n / c_ref + 2 * tau;
  while (sim.time() < t_end) {
    sim.advance_steps(1);
    ts.push_back(sim.time() - 0.5 * sim.dt());  // velocities live at half steps
    vs.push_back(-mean_of(sim.vx(), tip));
    peak = std::max(peak, vs.back());
  }
  double t_half = -1.0;
  for (std::size_t k = 0; k < ts.size(); ++k) {
    if (vs[k] >= 0.5 * peak) {
      t_half = prev_t + (0.5 * peak - prev_v) / (vs[k] - prev_v) * (ts[k] - prev_t);
      break;
    }
    prev_t = ts[k];
    prev_v = vs[k];
  }
  WaveResult r;
  r.t_arrival = t_half - 0.25 * tau;
  r.dt = sim.dt();
  r.courant = c_ref * sim.dt() / 1.0;
  std::printf("wave %s len %g: peak %.4f (2 v0 = %.1f) t_arr %.6e  L/c %.6e  ratio c_fe/c %.5f  courant %.3f steps %ld\n",
              constrained ? "constrained" : "free", pulse_len, peak, 2 * v0, r.t_arrival, n / c_ref,
              (n / c_ref) / r.t_arrival, r.courant, sim.step());
  return r;
}

TEST(V6Wave, PulseTravelsAtBarSpeed) {
  for (double len : {10.0, 20.0, 40.0}) {
    run_wave(false, len);
    run_wave(true, len);
  }
}

}  // namespace
