/// \file test_orthotropic.cpp
/// Unit tests of core/materials/orthotropic: parameter validation (V6 item 6: every rejection
/// names the key and the bound) and the rotated compliance / stiffness against the classical
/// laminate transformation formulas (Jones, Mechanics of Composite Materials, 2nd ed.,
/// Eq. 2.88, written for the engineering-shear compliance, theta from x to axis 1).
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "core/materials/orthotropic.hpp"

namespace {

namespace lf = lamiflow;

/// Message of the std::invalid_argument that validate() throws, or "" if it accepts.
std::string rejection(const lf::OrthotropicParams& p) {
  try {
    lf::validate(p, "materials.wft");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(OrthotropicValidate, AcceptsTable2Defaults) { EXPECT_EQ(rejection(lf::OrthotropicParams{}), ""); }

TEST(OrthotropicValidate, RejectsNu12AboveSqrtE1OverE2) {
  lf::OrthotropicParams p;
  p.E1 = 4000.0;
  p.E2 = 1000.0;  // bound sqrt(E1/E2) = 2
  p.nu12 = 2.5;
  const std::string m = rejection(p);
  EXPECT_TRUE(contains(m, "materials.wft")) << m;
  EXPECT_TRUE(contains(m, "nu12 = 2.5")) << m;
  EXPECT_TRUE(contains(m, "sqrt(E1/E2) = 2")) << m;
  p.nu12 = 2.0;  // the bound itself is excluded (it makes the compliance singular)
  EXPECT_TRUE(contains(rejection(p), "nu12")) << rejection(p);
  p.nu12 = -2.5;
  EXPECT_TRUE(contains(rejection(p), "nu12 = -2.5")) << rejection(p);
  p.nu12 = 0.067;
  p.nu13 = 3.0;  // bound sqrt(E1/E3) = sqrt(4000/1000) = 2
  EXPECT_TRUE(contains(rejection(p), "sqrt(E1/E3) = 2")) << rejection(p);
}

TEST(OrthotropicValidate, RejectsNonPositiveModuli) {
  struct Case {
    const char* key;
    double lf::OrthotropicParams::*field;
    double value;
  };
  const Case cases[] = {{"E1", &lf::OrthotropicParams::E1, 0.0},   {"E2", &lf::OrthotropicParams::E2, -1.0},
                        {"E3", &lf::OrthotropicParams::E3, 0.0},   {"G12", &lf::OrthotropicParams::G12, 0.0},
                        {"G13", &lf::OrthotropicParams::G13, -5.0}, {"G23", &lf::OrthotropicParams::G23, 0.0},
                        {"density", &lf::OrthotropicParams::density, 0.0}};
  for (const Case& c : cases) {
    lf::OrthotropicParams p;
    p.*c.field = c.value;
    const std::string m = rejection(p);
    EXPECT_TRUE(contains(m, std::string(c.key) + " = ")) << c.key << ": " << m;
    EXPECT_TRUE(contains(m, "> 0")) << c.key << ": " << m;
  }
  lf::OrthotropicParams p;
  p.E1 = std::nan("");
  EXPECT_TRUE(contains(rejection(p), "E1 = nan")) << rejection(p);
}

TEST(OrthotropicValidate, RejectsNonPositiveDefiniteCompliance) {
  // Every |nu| is inside its own bound (1), but delta = 1 - 3 (0.9)^2 - 2 (0.9)^3 = -2.888.
  lf::OrthotropicParams p;
  p.E1 = p.E2 = p.E3 = 1000.0;
  p.nu12 = p.nu13 = p.nu23 = 0.9;
  const std::string m = rejection(p);
  EXPECT_TRUE(contains(m, "not positive definite")) << m;
  EXPECT_TRUE(contains(m, "delta > 0")) << m;
  EXPECT_TRUE(contains(m, "= -2.888")) << m;
  EXPECT_TRUE(contains(m, "nu12") && contains(m, "nu13") && contains(m, "nu23")) << m;
  // Isotropic limit: delta = (1 + nu)^2 (1 - 2 nu) > 0 up to nu = 0.5, not beyond.
  p.nu12 = p.nu13 = p.nu23 = 0.49;
  EXPECT_EQ(rejection(p), "");
  p.nu12 = p.nu13 = p.nu23 = 0.51;
  EXPECT_TRUE(contains(rejection(p), "not positive definite")) << rejection(p);
}

TEST(OrthotropicValidate, RejectsHourglassAndAngleOutOfRange) {
  lf::OrthotropicParams p;
  p.hourglass = -0.5;
  EXPECT_TRUE(contains(rejection(p), "hourglass = -0.5")) << rejection(p);
  EXPECT_TRUE(contains(rejection(p), "[0, 10]")) << rejection(p);
  p.hourglass = 1.0;
  p.angle_deg = INFINITY;
  EXPECT_TRUE(contains(rejection(p), "angle_deg = inf")) << rejection(p);
}

/// Distinct constants, so that every transformation term is exercised.
lf::OrthotropicParams distinct(double angle) {
  lf::OrthotropicParams p;
  p.E1 = 4000.0;
  p.E2 = 2500.0;
  p.E3 = 1000.0;
  p.nu12 = 0.12;
  p.nu13 = 0.3;
  p.nu23 = 0.25;
  p.G12 = 300.0;
  p.G13 = 250.0;
  p.G23 = 200.0;
  p.angle_deg = angle;
  return p;
}

/// Round-off bound on compliance entries of size ~1/G = 5e-3 MPa^-1 after the 6x6
/// rotation (a few tens of ulps).
constexpr double COMPLIANCE_ROUND_OFF = 1e-16;

TEST(OrthotropicCompliance, MaterialAxesAtZeroAngle) {
  const auto p = distinct(0.0);
  const auto s = lf::compliance_global(p);
  EXPECT_NEAR(s[0], 1 / p.E1, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(s[7], 1 / p.E2, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(s[14], 1 / p.E3, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(s[1], -p.nu12 / p.E1, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(s[2], -p.nu13 / p.E1, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(s[8], -p.nu23 / p.E2, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(s[21], 1 / p.G12, COMPLIANCE_ROUND_OFF);  // engineering shear: 2 eps12 = sigma12 / G12
  EXPECT_NEAR(s[28], 1 / p.G13, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(s[35], 1 / p.G23, COMPLIANCE_ROUND_OFF);
}

class OrthotropicRotation : public ::testing::TestWithParam<double> {};

TEST_P(OrthotropicRotation, MatchesLaminateTransformation) {
  const double th = GetParam() * M_PI / 180.0, m = std::cos(th), n = std::sin(th);
  const auto p = distinct(GetParam());
  const auto l = lf::compliance_global(distinct(0.0));
  const auto g = lf::compliance_global(p);
  // Local entries in Jones' names (6 = in-plane shear = our Voigt index 3).
  const double S11 = l[0], S22 = l[7], S12 = l[1], S66 = l[21], S13 = l[2], S23 = l[8];
  const double S55 = l[28], S44 = l[35];  // 1/G13, 1/G23
  const double m2 = m * m, n2 = n * n;
  const double b11 = S11 * m2 * m2 + (2 * S12 + S66) * m2 * n2 + S22 * n2 * n2;
  const double b22 = S11 * n2 * n2 + (2 * S12 + S66) * m2 * n2 + S22 * m2 * m2;
  const double b12 = (S11 + S22 - S66) * m2 * n2 + S12 * (m2 * m2 + n2 * n2);
  const double b16 = (2 * S11 - 2 * S12 - S66) * m2 * m * n - (2 * S22 - 2 * S12 - S66) * m * n2 * n;
  const double b26 = (2 * S11 - 2 * S12 - S66) * m * n2 * n - (2 * S22 - 2 * S12 - S66) * m2 * m * n;
  const double b66 = 2 * (2 * S11 + 2 * S22 - 4 * S12 - S66) * m2 * n2 + S66 * (m2 * m2 + n2 * n2);
  const double b13 = S13 * m2 + S23 * n2, b23 = S13 * n2 + S23 * m2, b36 = 2 * (S13 - S23) * m * n;
  const double b55 = S55 * m2 + S44 * n2, b44 = S55 * n2 + S44 * m2, b45 = m * n * (S55 - S44);
  const std::array<double, 36> expect = {
      b11, b12, b13, b16, 0,   0,    //
      b12, b22, b23, b26, 0,   0,    //
      b13, b23, l[14], b36, 0, 0,    //
      b16, b26, b36, b66, 0,   0,    //
      0,   0,   0,   0,   b55, b45,  //
      0,   0,   0,   0,   b45, b44};
  for (int k = 0; k < 36; ++k) EXPECT_NEAR(g[k], expect[k], COMPLIANCE_ROUND_OFF) << "entry " << k;
  // The stiffness is its inverse.
  const auto c = lf::stiffness_global(p);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j) {
      double sc = 0.0;
      for (int k = 0; k < 6; ++k) sc += g[6 * i + k] * c[6 * k + j];
      EXPECT_NEAR(sc, i == j ? 1.0 : 0.0, 1e-12) << i << "," << j;
    }
}

INSTANTIATE_TEST_SUITE_P(InPlaneAngles, OrthotropicRotation, ::testing::Values(0.0, 30.0, 45.0, 90.0, -60.0));

TEST(OrthotropicCompliance, NinetyDegreesSwapsTheInPlaneAxes) {
  const auto g = lf::compliance_global(distinct(90.0));
  const auto p = distinct(0.0);
  EXPECT_NEAR(g[0], 1 / p.E2, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(g[7], 1 / p.E1, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(g[2], -p.nu23 / p.E2, COMPLIANCE_ROUND_OFF);
  EXPECT_NEAR(g[28], 1 / p.G23, COMPLIANCE_ROUND_OFF);
}

}  // namespace
