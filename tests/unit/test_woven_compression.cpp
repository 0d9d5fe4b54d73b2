/// The woven layer's compression-stable volume term (core/materials/orthotropic_kernel.hpp,
/// core/README.md "WFT orthotropic layer"): one woven element in laterally confined
/// compression (uniaxial strain, F = diag(1, 1, lambda)) past the stretch 1/sqrt(3) where St.
/// Venant-Kirchhoff alone peaks, held at rest at the end, against the closed form
///   sigma33 = C33 lambda (lambda^2 - 1) / 2 + K (ln lambda / lambda - (lambda - 1)),
/// K = the Voigt bulk modulus of C.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "app/case_file.hpp"
#include "core/case.hpp"
#include "core/materials/orthotropic.hpp"
#include "core/simulation.hpp"

namespace lamiflow {
namespace {

struct Confined {
  double lambda = 1.0, sigma33 = 0.0;
};

/// Compresses a 1 mm woven cube by `stroke` mm (ramps of 0.05 s, 1 mm/s between), then holds
/// it at rest for 0.2 s (the bulk viscosity is zero at rest: the stress is the elastic one).
Confined compress(double stroke) {
  const std::string text = fmt::format(R"(
[mesh]
type = "block"
[mesh.block]
size = [1.0, 1.0, 1.0]
divisions = [1, 1, 1]
stack_axis = "z"
[materials.wft]
type = "orthotropic"
E1 = 4000.0
E2 = 4000.0
nu12 = 0.067
G12 = 300.0
[[bc]]
type = "fixed"
nodes = "zmin"
components = ["z"]
[[bc]]
type = "fixed"
nodes = "xmin"
components = ["x"]
[[bc]]
type = "fixed"
nodes = "xmax"
components = ["x"]
[[bc]]
type = "fixed"
nodes = "ymin"
components = ["y"]
[[bc]]
type = "fixed"
nodes = "ymax"
components = ["y"]
[[bc]]
type = "velocity"
nodes = "zmax"
components = ["z"]
velocity = -1.0
history = [[0.0, 0.0], [0.05, 1.0], [{0}, 1.0], [{1}, 0.0]]
[time]
end_time = {2}
mass_scaling = "fixed"
target_dt = 1e-5
max_volume_change = 0.9
[output]
frames = 1
progress_seconds = 0
)", stroke, stroke + 0.05, stroke + 0.25);
  Simulation s(build_model(app::parse_case(text, "woven_compression")));
  s.run();
  Confined c;
  const auto [lo, hi] = std::minmax_element(s.z().begin(), s.z().end());
  c.lambda = *hi - *lo;
  c.sigma33 = s.stress(2)[0];
  return c;
}

double closed_form(double lambda) {
  OrthotropicParams p;
  p.E1 = 4000.0;
  p.E2 = 4000.0;
  p.nu12 = 0.067;
  p.G12 = 300.0;
  const std::array<double, 36> C = stiffness_global(p);
  const double K = (C[0] + C[7] + C[14] + 2.0 * (C[1] + C[2] + C[8])) / 9.0;
  const double svk = C[14] * lambda * (lambda * lambda - 1.0) / 2.0;
  return svk + (lambda < 1.0 ? K * (std::log(lambda) / lambda - (lambda - 1.0)) : 0.0);
}

TEST(WovenCompression, ConfinedCompressionPastTheStVenantKirchhoffPeakStiffens) {
  const Confined a = compress(0.4), b = compress(0.7);
  ASSERT_NEAR(a.lambda, 0.6, 1e-6);
  ASSERT_NEAR(b.lambda, 0.3, 1e-6);
  // 1e-3 relative: the residual of the ring-down after 0.2 s at rest (mass-scaled element,
  // bulk-viscosity damped) and round-off; the closed form is the kernel's law exactly.
  EXPECT_NEAR(a.sigma33, closed_form(a.lambda), 1e-3 * std::abs(closed_form(a.lambda)));
  EXPECT_NEAR(b.sigma33, closed_form(b.lambda), 1e-3 * std::abs(closed_form(b.lambda)));
  // St. Venant-Kirchhoff alone is less compressive at 0.3 than at 0.6 (it softens past
  // 1/sqrt(3)); with the volume term the stress keeps growing.
  EXPECT_LT(b.sigma33, a.sigma33);
}

}  // namespace
}  // namespace lamiflow
