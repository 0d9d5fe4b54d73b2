/// `lamiflow rheology`: Eqs. (1)-(2) of the seed, the model-consistent calibration of V4, the
/// shipped example data, bad data.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "optimize/characterize/rheology_tool.hpp"
#include "tests/unit/characterization_data.hpp"
#include "optimize/squeeze_calibration.hpp"

namespace fs = std::filesystem;
using namespace lamiflow;

namespace {

fs::path write_temp(const std::string& name, const std::string& text) { return test::write_temp_file("lamiflow_rheology_test", name, text); }

std::string data_dir() { return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/data/rheometer/"; }

}  // namespace

// NLopt against the linear least-squares solution: for a fixed ratio the homogeneous response
// is proportional to eta_E, so eta_E = eta_ref * sum(m s) / sum(m m). Tolerance 1e-7 rel
// (xtol 1e-9 on log eta_E).
TEST(Rheology, NloptFitEqualsTheLinearLeastSquaresSolution) {
  test::RheometerSpec s;
  s.force_noise = 0.02;
  s.displacement_noise = 0.002;
  const auto p = write_temp("noisy.csv", test::rheometer_csv(s));
  characterize::RheologyOptions o;
  o.files = {p.string()};
  o.calibrate = "iiso";
  const auto r = characterize::analyze_rheology(o);
  const auto& sp = r.specimens[0];
  optimize::SqueezeFitOptions fo;
  const std::vector<double> m =
      optimize::squeeze_model_stress(fo, 1.0, 1.0 / 50.0, optimize::SqueezeHistory{sp.t, sp.h, sp.rate});
  double smm = 0.0, sms = 0.0;
  for (const std::size_t i : sp.window) smm += m[i] * m[i], sms += m[i] * sp.stress[i];
  EXPECT_NEAR(r.fit.eta_E / (sms / smm) - 1.0, 0.0, 1e-7);
}

// The single-element solver response agrees with the homogeneous one it is compared with:
// the difference is the penalty volume change |J - 1| = p/kappa ~ 3e-4 and the mass-scaled
// inertia (V10, ~1e-5). Tolerance 1e-3 of the window stress (measured 1.1e-4).
TEST(Rheology, SolverResponseMatchesTheHomogeneousResponse) {
  test::RheometerSpec s;
  const auto p = write_temp("model.csv", test::rheometer_csv(s));
  const characterize::CsvTable tb = characterize::read_csv(p.string());
  const auto sp = characterize::reduce_rheometer(tb, 100.0, 9.5, 0.2, 1.0, 7);
  SuspensionParams par;
  par.eta_E = 15.93;
  par.eta_S = 15.93 / 50;
  const optimize::SqueezeHistory h{sp.t, sp.h, sp.rate};
  const auto hom = optimize::homogeneous_squeeze_stress(par, h);
  optimize::SolverResponseInfo info;
  const auto sol = optimize::solver_squeeze_stress(par, h, {}, &info);
  double emax = 0.0, smax = 0.0;
  for (const std::size_t i : sp.window) {
    emax = std::max(emax, std::abs(sol[i] - hom[i]));
    smax = std::max(smax, hom[i]);
  }
  EXPECT_LT(emax / smax, 1e-3) << "steps " << info.steps << ", max |J-1| " << info.max_volume_error;
  // The gap follows the data to a few micrometres: the local line fit rounds the speed kink
  // at the end of the ramp (2.4 um measured).
  EXPECT_LT(info.max_gap_error, 5e-3);
  std::printf("[ measured ] solver vs homogeneous: %.2e of the window stress, %ld steps, max |J-1| %.2e\n", emax / smax,
              info.steps, info.max_volume_error);
}

// The shipped example: three specimens generated from the model (IISO, planar isotropic,
// eta_E = 15.6, 15.93, 16.3 MPa*s, ratio 50, h0 = 9.4, 9.5, 9.6 mm) with 1 % force noise,
// a 5 N load-cell offset and 2 um displacement noise. Each apparent value must be within
// 0.5 % of 3 eta* = 0.295 eta_E and each fitted eta_E within 0.5 % of its generating value:
// the noise gives about 0.1 % (1 sigma) on the window means, the offset 0.1 %.
TEST(Rheology, ExampleDataGiveTheirGeneratingViscosities) {
  characterize::RheologyOptions o;
  o.files = {data_dir() + "specimen_1.csv", data_dir() + "specimen_2.csv", data_dir() + "specimen_3.csv"};
  o.calibrate = "iiso";
  const auto r = characterize::analyze_rheology(o);
  const double truth[3] = {15.6, 15.93, 16.3};
  ASSERT_EQ(r.specimens.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.specimens[i].eta_E_apparent / (0.295 * truth[i]) - 1.0, 0.0, 5e-3) << i;
    EXPECT_NEAR(r.specimens[i].eta_E_model / truth[i] - 1.0, 0.0, 5e-3) << i;
  }
  EXPECT_NEAR(r.fit.eta_E / 15.94 - 1.0, 0.0, 1e-2);
  EXPECT_GT(r.eta_E_apparent_std, 0.0);
  EXPECT_TRUE(r.clipped);
}

// The ratio cannot be fitted from a squeeze with planar isotropic A: the response depends on
// eta_E/4 + 9 eta_S/4 only (V4), so the two sensitivities are collinear and the tool keeps the
// ratio and says so.
TEST(Rheology, RatioIsNotIdentifiableFromPlanarIsotropicSqueeze) {
  const auto p = write_temp("apparent47b.csv", test::apparent_fluid_csv(4.7));
  characterize::RheologyOptions o;
  o.files = {p.string()};
  o.calibrate = "iiso";
  o.fit_ratio = true;
  const auto r = characterize::analyze_rheology(o);
  EXPECT_FALSE(r.fit.ratio_identifiable);
  EXPECT_FALSE(r.fit.ratio_fitted);
  EXPECT_NEAR(r.fit.ratio, 50.0, 1e-12);
  EXPECT_NE(r.fit.note.find("not identifiable"), std::string::npos);
}

// With a 3-D random start (A0 = I/3) the orientation evolves during the squeeze, eta* changes
// along the curve and eta_E and eta_S become separately identifiable: the fit recovers both
// from noise-free model data. Tolerance 1e-3: the identification is weak (the two sensitivities
// are nearly collinear), so the NLopt stopping point is looser than for eta_E alone.
TEST(Rheology, RatioIsFittedWhenTheOrientationEvolves) {
  optimize::SqueezeFitOptions fo;
  fo.base.A0 = {1.0 / 3, 1.0 / 3, 1.0 / 3, 0, 0, 0};
  optimize::SqueezeHistory h;
  for (int i = 0; i <= 400; ++i) {
    const double t = 0.1 * i, hh = 9.5 - 0.1 * t;
    h.t.push_back(t), h.h.push_back(hh), h.rate.push_back(0.1 / hh);
  }
  const auto sig = optimize::squeeze_model_stress(fo, 12.0, 12.0 / 20.0, h);
  optimize::SqueezeSpecimen sp{"evolving", h, sig, {}};
  for (std::size_t i = 0; i < h.t.size(); ++i) sp.window.push_back(i);
  fo.fit_ratio = true;
  fo.ratio = 50.0;
  const auto r = optimize::fit_squeeze_viscosity({sp}, fo);
  EXPECT_TRUE(r.ratio_identifiable);
  EXPECT_TRUE(r.ratio_fitted);
  EXPECT_NEAR(r.eta_E / 12.0 - 1.0, 0.0, 1e-3);
  EXPECT_NEAR(r.ratio / 20.0 - 1.0, 0.0, 1e-3);
}

TEST(Rheology, BadDataNameFileAndRow) {
  characterize::RheologyOptions o;
  const auto expect_error = [&](const std::string& name, const std::string& text, std::vector<std::string> parts,
                                std::string window = "0.2,1") {
    o.files = {write_temp(name, text).string()};
    o.window = window;
    try {
      characterize::analyze_rheology(o);
      ADD_FAILURE() << name << ": no error";
    } catch (const characterize::DataError& e) {
      for (const auto& p : parts) EXPECT_NE(std::string(e.what()).find(p), std::string::npos) << e.what();
    }
  };
  const std::string head = "# diameter = 100\n# thickness = 9.5\n";
  expect_error("nocol.csv", head + "time,displacement,load\n0,0,0\n1,0.1,5\n2,0.2,6\n", {"nocol.csv", "missing column 'force'"});
  expect_error("nonmono.csv", head + "time,displacement,force\n0,0,0\n1,0.1,5\n2,0.05,6\n3,0.3,7\n",
               {"nonmono.csv, line 6", "displacement decreases"});
  expect_error("text.csv", head + "time,displacement,force\n0,0,0\n1,abc,5\n2,0.2,6\n", {"text.csv, line 5", "'abc'"});
  expect_error("window.csv", test::apparent_fluid_csv(4.7), {"window.csv", "no samples in the window"}, "0.6,1");
  expect_error("nodiam.csv", "time,displacement,force\n0,0,0\n1,0.1,5\n2,0.2,6\n", {"nodiam.csv", "diameter"});
}
