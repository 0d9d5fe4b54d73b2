/// Physical hourglass viscosity of the LFT element (core/materials/suspension_kernel.hpp,
/// HourglassModel::physical) against its closed forms, and the corner scaled Jacobian
/// (hex8::corner_scaled_jacobian) against exact values.
///
/// One free element, no boundary conditions, nodal velocities set to a pure hourglass mode
/// v_a = v0 h_a^alpha e_m (h^alpha the Flanagan-Belytschko base vectors, e_m an element axis):
/// the strain rate at the centroid is zero, so the IISO viscosity is eta_S (Eq. 14 with D = 0)
/// and the element dissipates only in its hourglass mode. The first history sample holds
/// the hourglass work of step 0, P dt0, so P = hourglass_energy / dt. Closed forms for a
/// box a x b x c (V = abc), coefficient 1, q = v0:
///   thickness mode (alpha = zeta xi, direction z):  P = 4 eta V q^2 / c^2   (3 eta / c^2 * 4/3)
///   twist mode (alpha = xi eta, direction z):       P = 4/3 eta V q^2 (1/a^2 + 1/b^2)
/// and rotated with the element, the same P (the co-rotated frame makes it objective).
/// Tolerance 1e-9 relative: the values are sums of a few products (round-off ~1e-15), but
/// the element moves during the step it is sampled on (dt ~ 1e-7 s against v0 = 1 mm/s:
/// a relative change of the geometry ~1e-7 a step), so the bound is set well above that.
#include <gtest/gtest.h>

#include <array>
#include <cmath>

#include "core/element/hex8.hpp"
#include "core/mesh/mesh.hpp"
#include "core/model.hpp"
#include "core/simulation.hpp"

namespace {

namespace lf = lamiflow;

constexpr double ETA_S = 0.094;
constexpr double TOL_HG = 1e-6;

/// The power of one box element a x b x c, rotated by `angle` about z, in hourglass mode
/// `alpha` (0: xi eta, 1: eta zeta, 2: zeta xi, 3: xi eta zeta) along element axis m.
double hourglass_power(double a, double b, double c, int alpha, int m, double angle) {
  lf::Mesh mesh = lf::make_block({0, 0, 0}, {a, b, c}, {1, 1, 1}, 2, {});
  const double cs = std::cos(angle), sn = std::sin(angle);
  for (std::size_t i = 0; i < mesh.n_nodes(); ++i) {
    const double x = mesh.x[i], y = mesh.y[i];
    mesh.x[i] = cs * x - sn * y;
    mesh.y[i] = sn * x + cs * y;
  }
  lf::SuspensionParams p;
  p.kappa = 88.7;
  p.hourglass_model = lf::HourglassModel::physical;
  p.hourglass = 1.0;
  lf::ModelSpec s;
  s.title = "hourglass";
  s.materials = {lf::MaterialSpec{"lft", p}};
  s.element_material.assign(1, 0);
  s.mesh = std::move(mesh);
  s.output.progress_seconds = 0.0;
  s.output.frames_enabled = false;
  s.time.end_time = 1.0;
  s.time.bulk_q1 = s.time.bulk_q2 = 0.0;
  lf::Simulation sim(s);
  // Node signs from the (undeformed) positions relative to the centroid, in the element frame.
  double cx = 0, cy = 0, cz = 0;
  for (std::size_t i = 0; i < 8; ++i) {
    cx += sim.x()[i] / 8;
    cy += sim.y()[i] / 8;
    cz += sim.z()[i] / 8;
  }
  const std::array<double, 3> axis[3] = {{cs, sn, 0.0}, {-sn, cs, 0.0}, {0.0, 0.0, 1.0}};
  for (std::size_t i = 0; i < 8; ++i) {
    const double d[3] = {sim.x()[i] - cx, sim.y()[i] - cy, sim.z()[i] - cz};
    double sgn[3];
    for (int k = 0; k < 3; ++k) {
      const double proj = d[0] * axis[k][0] + d[1] * axis[k][1] + d[2] * axis[k][2];
      sgn[k] = proj > 0 ? 1.0 : -1.0;
    }
    const double h = alpha == 0 ? sgn[0] * sgn[1] : alpha == 1 ? sgn[1] * sgn[2] : alpha == 2 ? sgn[2] * sgn[0] : sgn[0] * sgn[1] * sgn[2];
    sim.set_node_velocity(i, h * axis[m][0], h * axis[m][1], h * axis[m][2]);
  }
  sim.advance_steps(1);
  const auto& hist = sim.history();
  return hist.at("hourglass_energy").front() / hist.at("dt").front();
}

TEST(HourglassPhysical, ThicknessModeOfAThinElementMatchesItsClosedForm) {
  const double a = 10, b = 8, c = 0.5, V = a * b * c;
  const double P = hourglass_power(a, b, c, 2, 2, 0.0);
  EXPECT_NEAR(P / (4.0 * ETA_S * V / (c * c)), 1.0, TOL_HG);
  // (a / c)^2 = 400 times the in-plane bending mode of the same element (alpha zeta xi along x).
  const double Pin = hourglass_power(a, b, c, 2, 0, 0.0);
  EXPECT_NEAR(Pin / (4.0 * ETA_S * V / (a * a)), 1.0, TOL_HG);
}

TEST(HourglassPhysical, TwistAndTripleModesMatchTheirClosedForms) {
  const double a = 10, b = 8, c = 0.5, V = a * b * c;
  EXPECT_NEAR(hourglass_power(a, b, c, 0, 2, 0.0) / (4.0 / 3.0 * ETA_S * V * (1 / (a * a) + 1 / (b * b))), 1.0, TOL_HG);
  const double il2[3] = {1 / (a * a), 1 / (b * b), 1 / (c * c)};
  for (int m = 0; m < 3; ++m)
    EXPECT_NEAR(hourglass_power(a, b, c, 3, m, 0.0) / (4.0 / 9.0 * ETA_S * V * (2 * il2[m] + il2[0] + il2[1] + il2[2])), 1.0,
                TOL_HG)
        << "axis " << m;
}

TEST(HourglassPhysical, RotatedElementDissipatesTheSame) {
  for (const double angle : {0.3, 1.1, 2.5}) {
    EXPECT_NEAR(hourglass_power(10, 8, 0.5, 2, 2, angle) / hourglass_power(10, 8, 0.5, 2, 2, 0.0), 1.0, TOL_HG) << angle;
    EXPECT_NEAR(hourglass_power(10, 8, 0.5, 0, 1, angle) / hourglass_power(10, 8, 0.5, 0, 1, 0.0), 1.0, TOL_HG) << angle;
  }
}

TEST(CornerScaledJacobian, ExactValues) {
  double x[8], y[8], z[8];
  for (int a = 0; a < 8; ++a) {
    x[a] = 0.5 * (1 + lf::hex8::XI[a]) * 3.0;
    y[a] = 0.5 * (1 + lf::hex8::ETA[a]) * 2.0;
    z[a] = 0.5 * (1 + lf::hex8::ZETA[a]) * 0.1;
  }
  EXPECT_DOUBLE_EQ(lf::hex8::corner_scaled_jacobian(x, y, z), 1.0);  // any box: 1
  // Shear the top face by s along x: every corner's edges e_x, e_y and e_z + s e_x give
  // det / norms = c / sqrt(c^2 + s^2).
  const double s = 0.2;
  for (int a = 4; a < 8; ++a) x[a] += s;
  EXPECT_NEAR(lf::hex8::corner_scaled_jacobian(x, y, z), 0.1 / std::sqrt(0.01 + s * s), 1e-14);
  // Push node 6 through the face below it: that corner inverts while the centroid Jacobian stays positive.
  for (int a = 4; a < 8; ++a) x[a] -= s;
  z[6] = -0.05;
  EXPECT_LT(lf::hex8::corner_scaled_jacobian(x, y, z), 0.0);
  EXPECT_GT(lf::det(lf::hex8::parametric_gradient(x, y, z)), 0.0);
}

}  // namespace
