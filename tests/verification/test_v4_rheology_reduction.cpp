/// V4 of the verification catalog (seed 2.1.2 and A2.3): the rheometer data reduction of
/// Eqs. (1)-(2) applied to the model's squeeze response, and the model-consistent calibration
/// of eta_E from the measured apparent viscosity (`lamiflow rheology --calibrate`).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "../unit/characterization_data.hpp"
#include "app/rheology_tool.hpp"
#include "optimize/squeeze_response.hpp"

namespace fs = std::filesystem;
using namespace lamiflow;

namespace {

fs::path write_temp(const std::string& name, const std::string& text) {
  const fs::path d = fs::temp_directory_path() / "lamiflow_v4_rheology_test";
  fs::create_directories(d);
  const fs::path p = d / name;
  std::ofstream(p) << text;
  return p;
}

}  // namespace

// Eq. (1)-(2) on data of the model itself with Table 2 values: the apparent viscosity is the
// V4 closed form 3 eta* = 3 eta_S + (eta_E - 3 eta_S)/4 = 1.3865 MPa*s. Tolerance 1e-6 rel:
// noise-free data at constant speed in the window, where the local line fit of h(t) is exact;
// what is left is the 6-digit rounding of the CSV (~1e-7).
TEST(V4RheologyTool, ApparentViscosityOfTheModelIsThreeEtaStar) {
  test::RheometerSpec s;
  s.eta_E = 4.7;
  const auto p = write_temp("table2.csv", test::rheometer_csv(s));
  app::RheologyOptions o;
  o.files = {p.string()};
  const auto r = app::analyze_rheology(o);
  const double three_eta_star = 3 * 0.094 + (4.7 - 3 * 0.094) / 4.0;
  EXPECT_NEAR(r.eta_E_apparent / three_eta_star - 1.0, 0.0, 1e-6);
  EXPECT_NEAR(r.eta_S, r.eta_E_apparent / 50.0, 1e-15);
  // The seed's window 0.2..1 ends beyond the data (ln(9.5/6) = 0.4595): clipped and said so.
  EXPECT_TRUE(r.clipped);
  EXPECT_NEAR(r.used_hi, std::log(9.5 / 6.0), 1e-6);
}

// V4: a measured apparent viscosity of 4.7 MPa*s with eta_S = eta_E/50 gives, consistently with
// the IISO model and planar isotropic A0, eta_E = 4.7 / (3/50 + (1 - 3/50)/4) = 15.932 MPa*s
// (VERIFICATION.md quotes 15.93). The data are of a fluid with sigma = 4.7 eps_rate, not of the
// model. Tolerance 1e-6 rel: the fit is exact for such data, NLopt stops at xtol 1e-9 on
// log(eta_E); the 6-digit CSV rounding is below that.
TEST(V4RheologyTool, ModelConsistentFitOfTheMeasuredApparentViscosityV4) {
  const auto p = write_temp("apparent47.csv", test::apparent_fluid_csv(4.7));
  app::RheologyOptions o;
  o.files = {p.string()};
  o.calibrate = "iiso";
  const auto r = app::analyze_rheology(o);
  EXPECT_NEAR(r.eta_E_apparent, 4.7, 4.7e-6);
  const double expected = 4.7 / (3.0 / 50.0 + (1.0 - 3.0 / 50.0) / 4.0);
  EXPECT_NEAR(r.fit.eta_E / expected - 1.0, 0.0, 1e-6);
  EXPECT_NEAR(r.fit.eta_E, 15.93, 0.005);
  EXPECT_NEAR(r.fit.eta_S, r.fit.eta_E / 50.0, 1e-12);
  EXPECT_LT(r.fit.rms_relative, 1e-6);
  // The full tensor model gives the same squeeze response for planar isotropic A (V3a).
  o.calibrate = "tensor";
  EXPECT_NEAR(app::analyze_rheology(o).fit.eta_E / expected - 1.0, 0.0, 1e-6);
}


// End to end with the solver: the force history of one explicit element squeezed 9.5 -> 6 mm
// at 0.1 mm/s (Table 2 values, kappa = 88.7 MPa, mass scaling), written as rheometer data and
// reduced by the tool: the apparent viscosity is 3 eta* = 1.3865 MPa*s and the calibration
// (homogeneous response) returns eta_E = 4.7. Tolerance 1e-3 rel: the solver's penalty
// volume change |J - 1| <= 3e-4 and the force-to-stress conversion of Eq. (1), which assumes
// constant volume; measured values are printed.
TEST(V4RheologyTool, SolverForceHistoryReducesToThreeEtaStarAndCalibratesBackToEtaE) {
  optimize::SqueezeHistory h;
  for (int i = 0;; ++i) {
    const double t = 0.1 * i, u = t < 1.0 ? 0.05 * t * t : 0.1 * (t - 0.5);
    if (u > 3.5 + 1e-12) break;
    h.t.push_back(t), h.h.push_back(9.5 - u), h.rate.push_back((t < 1.0 ? 0.1 * t : 0.1) / (9.5 - u));
  }
  SuspensionParams p;  // Table 2: eta_E = 4.7, eta_S = 0.094, kappa = 88.7, planar isotropic A0
  optimize::SolverResponseInfo info;
  const std::vector<double> sigma = optimize::solver_squeeze_stress(p, h, {}, &info);
  std::string csv = "# diameter = 100\n# thickness = 9.5\ntime,displacement,force\n";
  for (std::size_t i = 0; i < h.t.size(); ++i)
    csv += fmt::format("{:.3f},{:.9f},{:.9f}\n", h.t[i], 9.5 - h.h[i],
                       sigma[i] * std::numbers::pi * 100.0 * 100.0 * 9.5 / (4.0 * h.h[i]));
  app::RheologyOptions o;
  o.files = {write_temp("solver.csv", csv).string()};
  o.calibrate = "iiso";
  const auto r = app::analyze_rheology(o);
  const double three_eta_star = 3 * 0.094 + (4.7 - 3 * 0.094) / 4.0;
  EXPECT_NEAR(r.eta_E_apparent / three_eta_star - 1.0, 0.0, 1e-3);
  EXPECT_NEAR(r.fit.eta_E / 4.7 - 1.0, 0.0, 1e-3);
  std::printf("[ measured ] apparent %.5f MPa*s (3 eta* = %.5f), calibrated eta_E %.5f MPa*s, max |J-1| %.2e\n",
              r.eta_E_apparent, three_eta_star, r.fit.eta_E, info.max_volume_error);
}
