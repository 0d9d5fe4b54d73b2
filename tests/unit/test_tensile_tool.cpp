/// `lamiflow tensile`: ASTM D3039 / D3518 chord moduli, nu12 from 45-degree specimens, the
/// material block (read back as a case), the shipped example data, bad data.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "app/case_file.hpp"
#include "optimize/characterize/tensile_tool.hpp"
#include "tests/unit/characterization_data.hpp"

namespace fs = std::filesystem;
using namespace lamiflow;

namespace {

fs::path write_temp(const std::string& name, const std::string& text) { return test::write_temp_file("lamiflow_tensile_test", name, text); }

std::string data_dir() { return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/data/tensile/"; }

}  // namespace

// Noise-free linear orthotropic data (Table 2 values): the chord moduli are the generating
// E1 and G12, and nu12 from the 45-degree specimen, 1/2 + E1/(2 E2) - E1 d(eps_x + eps_y)/d
// sigma_x, is the generating 0.067. Tolerance 1e-5 rel: the CSV carries 8 significant digits
// of strain and 4 decimals of force (1e-4 N of ~100 N).
TEST(Tensile, NoiseFreeDataGiveTheGeneratingConstants) {
  test::TensileSpec s0;
  s0.transverse = false;
  test::TensileSpec s45;
  s45.angle = 45.0;
  const auto p0 = write_temp("t0.csv", test::tensile_csv(s0));
  const auto p45 = write_temp("t45.csv", test::tensile_csv(s45));
  characterize::TensileOptions o;
  o.files = {p0.string(), p45.string()};
  const auto r = characterize::analyze_tensile(o);
  ASSERT_TRUE(r.has_E1 && r.has_G12 && r.has_nu12);
  EXPECT_NEAR(r.E1 / 4000.0 - 1.0, 0.0, 1e-5);
  EXPECT_NEAR(r.E2 / 4000.0 - 1.0, 0.0, 1e-5);  // = E1 (no 90-degree specimen)
  EXPECT_NEAR(r.G12 / 300.0 - 1.0, 0.0, 1e-5);
  EXPECT_NEAR(r.nu12, 0.067, 1e-4);  // amplified: E1 * slope ~ 0.93, so 1e-5 rel -> 1e-5 abs, plus rounding
  // The chord ranges: 1000-3000 microstrain axial, 2000-6000 shear.
  EXPECT_EQ(r.specimens[0].range_lo, 0.001);
  EXPECT_EQ(r.specimens[1].range_hi, 0.006);
}

// The block is a valid case-file section: read back through the case reader, it builds an
// orthotropic material with those constants.
TEST(Tensile, MaterialBlockIsAValidCaseSection) {
  test::TensileSpec s0;
  test::TensileSpec s45;
  s45.angle = -45.0;
  characterize::TensileOptions o;
  o.files = {write_temp("b0.csv", test::tensile_csv(s0)).string(), write_temp("b45.csv", test::tensile_csv(s45)).string()};
  o.material = "wft";
  const auto r = characterize::analyze_tensile(o);
  const std::string text = r.block +
                           "[mesh]\ntype = \"block\"\n[[layers]]\nmaterial = \"wft\"\nthickness = 1.0\n"
                           "[time]\nend_time = 1.0\n";
  const Case c = app::parse_case(text, "block.toml");
  const auto& m = c.materials.at("wft");
  EXPECT_EQ(m.type, "orthotropic");
  EXPECT_NEAR(m.ortho.E1, r.E1, 1e-3 * r.E1);
  EXPECT_NEAR(m.ortho.G12, r.G12, 1e-3 * r.G12);
  EXPECT_NEAR(m.ortho.nu12, r.nu12, 1e-3);
  EXPECT_NO_THROW(build_model(c));
}

// The shipped example: two 0-degree specimens (E1 = 3950, 4050 MPa, axial strain only, as the
// seed's 2-point tracking) and two 45-degree specimens (G12 = 295, 305 MPa, nu12 = 0.067),
// strain noise 1e-5 and force noise 0.05 N. E1 and G12 within 1 % of their generating means
// (the slope standard errors are ~0.2 %), nu12 within 0.015 (its amplification E1 d(eps_x +
// eps_y)/d sigma_x ~ 0.93 turns the ~0.5 % slope error into ~0.005 per specimen).
TEST(Tensile, ExampleDataGiveTheirGeneratingConstants) {
  characterize::TensileOptions o;
  o.files = {data_dir() + "wft_0deg_1.csv", data_dir() + "wft_0deg_2.csv", data_dir() + "wft_45deg_1.csv",
             data_dir() + "wft_45deg_2.csv"};
  const auto r = characterize::analyze_tensile(o);
  EXPECT_EQ(r.n0, 2);
  EXPECT_EQ(r.n45, 2);
  EXPECT_NEAR(r.E1 / 4000.0 - 1.0, 0.0, 1e-2);
  EXPECT_NEAR(r.G12 / 300.0 - 1.0, 0.0, 1e-2);
  EXPECT_NEAR(r.nu12, 0.067, 0.015);
  EXPECT_GT(r.E1_std, 0.0);
}

TEST(Tensile, BadDataNameFileAndRow) {
  const auto expect_error = [](const std::string& name, const std::string& text, const std::string& part) {
    characterize::TensileOptions o;
    o.files = {write_temp(name, text).string()};
    try {
      characterize::analyze_tensile(o);
      ADD_FAILURE() << name << ": no error";
    } catch (const characterize::DataError& e) {
      EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  test::TensileSpec s45;
  s45.angle = 45.0;
  s45.transverse = false;
  expect_error("no_y.csv", test::tensile_csv(s45), "missing column 'strain_y'");
  test::TensileSpec s0;
  s0.peak_strain = 0.0025;
  expect_error("short.csv", test::tensile_csv(s0), "chord range");
  expect_error("noarea.csv", "# angle = 0\nforce,strain_x\n0,0\n1,0.001\n", "cross section");
  expect_error("angle.csv", "# angle = 30\n# area = 25\nforce,strain_x\n0,0\n1,0.001\n", "angle = 30");
}
