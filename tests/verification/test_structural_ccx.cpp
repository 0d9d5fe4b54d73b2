/// Structural export solved by CalculiX (reports/structural_export.hpp, `lamiflow export`):
/// the order of the 21 anisotropic constants and of *ORIENTATION in ccx, a cantilever plate of
/// planar-isotropic LFT against the Timoshenko beam deflection with the Mori-Tanaka moduli, the
/// same plate with the fibres along x and along y, and an exported small tray.
///
/// ccx comes from the Debian package calculix-ccx (scripts/setup.sh installs it). Without it
/// these tests fail and say so: they are never skipped (tests/CMakeLists.txt).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <regex>
#include <set>
#include <sstream>

#include <fmt/format.h>

#include "core/materials/fibre_stiffness.hpp"
#include "core/materials/orthotropic.hpp"
#include "reports/structural_export.hpp"
#include "reports/structural_solve.hpp"
#include "reports/metrics.hpp"
#include "reports/results_file.hpp"
#include "tests/support/browser.hpp"
#include "tests/support/ccx.hpp"
#include "tests/support/cli.hpp"
#include "tests/support/orientation_moments.hpp"
#include "tests/support/run_case.hpp"
#include "tests/support/subprocess.hpp"

namespace lamiflow {
namespace {
namespace fs = std::filesystem;
using stiffness::Matrix6;

fs::path work_dir(const std::string& name) { return test::scratch_dir("ccx", name); }

using test::read_text;

using test::run_ccx;

std::vector<std::vector<double>> dat_block(const fs::path& dat, const std::string& what) { return reports::ccx_dat_block(dat.string(), what); }

/// A fully anisotropic stiffness: the GF/PP cell rotated into a random frame.
Matrix6 anisotropic_sample(double R[3][3]) {
  const stiffness::Constituents c{72000.0, 0.22, 1500.0, 0.35, 0.2, 30.0};
  const Matrix6 cell = stiffness::averaged_stiffness(c, stiffness::Model::mori_tanaka, orientation::Closure::ibof,
                                                     {0.6, 0.3, 0.1, 0, 0, 0});
  const double th = 0.7, ph = 0.4;
  const double Rz[3][3] = {{std::cos(th), -std::sin(th), 0}, {std::sin(th), std::cos(th), 0}, {0, 0, 1}};
  const double Rx[3][3] = {{1, 0, 0}, {0, std::cos(ph), -std::sin(ph)}, {0, std::sin(ph), std::cos(ph)}};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      R[i][j] = 0;
      for (int k = 0; k < 3; ++k) R[i][j] += Rz[i][k] * Rx[k][j];
    }
  return cell;
}

/// One unit-cube C3D8 under the homogeneous engineering strain eps (every node displaced by
/// eps . X): ccx's stress at the integration points against C eps.
std::vector<double> ccx_homogeneous_stress(const std::string& material_and_section, const double eps[6], const std::string& name) {
  const fs::path d = work_dir(name);
  std::ofstream f(d / "cube.inp");
  const double X[8][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}, {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1}};
  f << "*NODE, NSET=NALL\n";
  for (int a = 0; a < 8; ++a) f << a + 1 << ", " << X[a][0] << ", " << X[a][1] << ", " << X[a][2] << "\n";
  f << "*ELEMENT, TYPE=C3D8, ELSET=EALL\n1, 1, 2, 3, 4, 5, 6, 7, 8\n" << material_and_section << "*STEP\n*STATIC\n*BOUNDARY\n";
  // u_i = eps_ij X_j with the tensor strain (engineering shears halved).
  const double e[3][3] = {{eps[0], eps[3] / 2, eps[4] / 2}, {eps[3] / 2, eps[1], eps[5] / 2}, {eps[4] / 2, eps[5] / 2, eps[2]}};
  for (int a = 0; a < 8; ++a)
    for (int i = 0; i < 3; ++i) {
      const double u = e[i][0] * X[a][0] + e[i][1] * X[a][1] + e[i][2] * X[a][2];
      f << fmt::format("{}, {}, {}, {:.15g}\n", a + 1, i + 1, i + 1, u);
    }
  f << "*EL PRINT, ELSET=EALL\nS\n*END STEP\n";
  f.close();
  EXPECT_EQ(run_ccx(d, "cube"), 0) << read_text(d / "ccx.log");
  const auto rows = dat_block(d / "cube.dat", "stresses");
  EXPECT_EQ(rows.size(), 8u);
  if (rows.empty()) return {};
  return {rows[0].begin() + 2, rows[0].end()};
}

TEST(StructuralCcx, AnisoConstantsAndOrientationOrderInCalculix) {
  // A homogeneous strain is reproduced exactly by C3D8 (every integration point): ccx's stress
  // equals C eps to its print precision (7 digits: 1e-6 relative to the largest stress).
  double R[3][3];
  const Matrix6 Cl = anisotropic_sample(R);
  double RT[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) RT[i][j] = R[j][i];
  const Matrix6 Cg = stiffness::rotate_to_axes(Cl, RT);  // Cl given in the axes R's columns
  const double eps[6] = {1e-3, -4e-4, 2.5e-4, 7e-4, -3e-4, 5e-4};
  double expect[6] = {0};
  double smax = 0;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) expect[i] += Cg[6 * i + j] * eps[j];
    smax = std::max(smax, std::abs(expect[i]));
  }
  // (a) the global matrix as *ELASTIC, TYPE=ANISO (order of the 21 constants)
  const std::string global = "*MATERIAL, NAME=M\n*ELASTIC, TYPE=ANISO\n" + reports::abaqus_aniso_lines(Cg) + "*SOLID SECTION, ELSET=EALL, MATERIAL=M\n";
  const auto s1 = ccx_homogeneous_stress(global, eps, "aniso_order");
  ASSERT_EQ(s1.size(), 6u);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s1[i], expect[i], 1e-6 * smax) << "component " << i;
  // (b) the local matrix with *ORIENTATION (axis 1 and axis 2 as the export writes them)
  const std::string local = "*MATERIAL, NAME=M\n*ELASTIC, TYPE=ANISO\n" + reports::abaqus_aniso_lines(Cl) +
                            fmt::format("*ORIENTATION, NAME=O, SYSTEM=RECTANGULAR\n{:.15g}, {:.15g}, {:.15g}, {:.15g}, {:.15g}, {:.15g}\n",
                                        R[0][0], R[1][0], R[2][0], R[0][1], R[1][1], R[2][1]) +
                            "*SOLID SECTION, ELSET=EALL, MATERIAL=M, ORIENTATION=O\n";
  const auto s2 = ccx_homogeneous_stress(local, eps, "orientation");
  ASSERT_EQ(s2.size(), 6u);
  // ccx prints the stress of an element with an orientation in its local axes: rotate back.
  const double sl[3][3] = {{s2[0], s2[3], s2[4]}, {s2[3], s2[1], s2[5]}, {s2[4], s2[5], s2[2]}};
  double sg[3][3] = {};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) sg[i][j] += R[i][k] * sl[k][l] * R[j][l];
  const double s2g[6] = {sg[0][0], sg[1][1], sg[2][2], sg[0][1], sg[0][2], sg[1][2]};
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s2g[i], expect[i], 1e-6 * smax) << "component " << i << " local " << s2[i];
}

constexpr double L = 100.0, B = 5.0, H = 5.0, P = 10.0;  // mm, mm, mm, N

/// A lamiflow run of the unmoved 100 x width x 5 mm LFT bar (tests/support/ccx.hpp) in a
/// scratch folder `name`; `material` replaces the LFT material table when given.
fs::path plate_run(const std::string& name, const std::string& A0, const std::string& material = "", const std::string& run_args = " --no-report",
                   double width = B) {
  const fs::path d = work_dir(name);
  test::run_unmoved_bar(d, A0, material, run_args, width);
  return d;
}

const std::string LFT_SETS =
    " --set structure.lft.fibre_modulus=72000 --set structure.lft.fibre_poisson=0.22"
    " --set structure.lft.matrix_modulus=1500 --set structure.lft.matrix_poisson=0.35"
    " --set structure.lft.fibre_volume_fraction=0.2";

/// Exports the run, clamps x = 0, puts the tip load P (-z, spread evenly over the nodes of
/// x = L), solves and returns the mean tip deflection.
double cantilever_tip(const fs::path& d, const std::string& sets = "") {
  const auto r = test::run_cli("export " + (d / "run").string() + " --format abaqus -o " + (d / "plate.inp").string() + LFT_SETS + sets);
  EXPECT_EQ(r.rc, 0) << r.out;
  const test::CantileverTip tip = test::cantilever_tip_of_deck(d, "plate.inp", "job", P);
  EXPECT_EQ(tip.nodes, 15u);  // 3 x 5 nodes
  return tip.w;
}

/// Timoshenko cantilever: P L^3/(3 E I) + P L/(k G A), k = 5/6 (rectangle), with E = 1/S11
/// and G = 1/S55 (the x-z shear) of the stiffness in the beam's axes.
double timoshenko(const Matrix6& C, double width = B) {
  const Matrix6 S = stiffness::inverse(C);
  const double E = 1.0 / S[0], G = 1.0 / S[28];
  const double I = width * H * H * H / 12.0, A = width * H;
  return P * L * L * L / (3.0 * E * I) + P * L / (5.0 / 6.0 * G * A);
}

stiffness::Constituents gf_pp() { return {72000.0, 0.22, 1500.0, 0.35, 0.2, 50.0}; }

// Tolerance 2 % (issue 18): the 3-D clamp (Poisson contraction held at x = 0) and the
// St. Venant zone under the point-wise tip load are not in the beam formula; for L/H = 20 they
// are of the order (H/L)^2 and a few tenths of a percent here, C3D8I (incompatible modes) is
// exact in pure bending of rectangular elements.
constexpr double TOL_BEAM = 0.02;

TEST(StructuralCcx, PlanarIsotropicCantileverMatchesTheBeamFormula) {
  const fs::path d = plate_run("planar", "[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]");
  const double w = cantilever_tip(d);
  // The closed form uses the exact A4 of planar random orientation (the fourth moment of 12
  // equally spaced in-plane directions, exact for any count >= 5), not the closure: the export's
  // IBOF closure is exact there to 1e-5 (tests/unit/core/test_fibre_stiffness.cpp).
  double A4[3][3][3][3];
  test::planar_random_a4(A4);
  const Matrix6 C = stiffness::orientation_average(stiffness::unit_cell(gf_pp(), stiffness::Model::mori_tanaka), {0.5, 0.5, 0, 0, 0, 0}, A4);
  const double w0 = timoshenko(C);
  RecordProperty("tip_ccx_mm", std::to_string(w));
  RecordProperty("tip_closed_form_mm", std::to_string(w0));
  std::printf("planar-isotropic cantilever: ccx %.6f mm, closed form %.6f mm, difference %.3f %%\n", w, w0, 100 * (w / w0 - 1));
  EXPECT_NEAR(w / w0, 1.0, TOL_BEAM);
}

TEST(StructuralCcx, FibresAlongXAndAlongYDifferAsTheClosedFormSays) {
  const double wx = cantilever_tip(plate_run("along_x", "[1.0, 0.0, 0.0, 0.0, 0.0, 0.0]"));
  const double wy = cantilever_tip(plate_run("along_y", "[0.0, 1.0, 0.0, 0.0, 0.0, 0.0]"));
  const auto avg = [](const Sym3<double>& A) {
    return stiffness::averaged_stiffness(gf_pp(), stiffness::Model::mori_tanaka, orientation::Closure::ibof, A);
  };
  const double wx0 = timoshenko(avg({1, 0, 0, 0, 0, 0})), wy0 = timoshenko(avg({0, 1, 0, 0, 0, 0}));
  std::printf("aligned cantilever: along x ccx %.6f closed %.6f (%.3f %%), along y ccx %.6f closed %.6f (%.3f %%), ratio ccx %.4f closed %.4f\n",
              wx, wx0, 100 * (wx / wx0 - 1), wy, wy0, 100 * (wy / wy0 - 1), wy / wx, wy0 / wx0);
  EXPECT_NEAR(wx / wx0, 1.0, TOL_BEAM);
  EXPECT_NEAR(wy / wy0, 1.0, TOL_BEAM);
  EXPECT_NEAR((wy / wx) / (wy0 / wx0), 1.0, TOL_BEAM);
  EXPECT_GT(wy / wx, 3.0);  // E1/E2 of the aligned cell is 6.1: the ratio cannot be near 1
}

TEST(StructuralCcx, HalpinTsaiPlanarCantileverMatchesTheBeamFormula) {
  // The second unit-cell model through the same chain (structure.model = halpin-tsai).
  const double w = cantilever_tip(plate_run("planar_ht", "[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]"), " --set structure.model=halpin-tsai");
  double A4[3][3][3][3];
  test::planar_random_a4(A4);
  const double w0 = timoshenko(stiffness::orientation_average(stiffness::unit_cell(gf_pp(), stiffness::Model::halpin_tsai), {0.5, 0.5, 0, 0, 0, 0}, A4));
  std::printf("Halpin-Tsai planar cantilever: ccx %.6f mm, closed form %.6f mm, difference %.3f %%\n", w, w0, 100 * (w / w0 - 1));
  EXPECT_NEAR(w / w0, 1.0, TOL_BEAM);
}

TEST(StructuralCcx, WovenBarWithTheWarpAcrossMatchesTheBeamFormula) {
  // A woven bar with the warp at 90 deg (along y): the bar's axis x is the weft, the x-z shear
  // the fabric's 2-3 shear. [structure.wft] E2 = 10000 and G23 = 2000 MPa (unlike E1, G13) so
  // that a wrong axis changes the deflection by a factor 2: the closed form takes the stiffness
  // of core's orthotropic law rotated by its own angle, the export rotates by *ORIENTATION.
  const std::string wft = "[materials.fabric]\ntype = \"orthotropic\"\nangle = 90.0\n";
  const double w = cantilever_tip(plate_run("woven90", "", wft), " --set structure.wft.E2=10000 --set structure.wft.G23=2000");
  OrthotropicParams q{20000.0, 10000.0, 5000.0, 0.067, 0.3, 0.3, 3950.0, 3950.0, 2000.0};
  q.angle_deg = 90.0;
  const double w0 = timoshenko(stiffness_global(q));
  std::printf("woven bar, warp at 90 deg: ccx %.6f mm, closed form %.6f mm, difference %.3f %%\n", w, w0, 100 * (w / w0 - 1));
  EXPECT_NEAR(w / w0, 1.0, TOL_BEAM);
}

TEST(StructuralExportCli, MissingOrBadPropertiesNameTheKeys) {
  // Bad input (README "Reliability"): exit 2 and a message naming each key and its range.
  const fs::path d = plate_run("bad_input", "[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]");
  const std::string run = (d / "run").string(), out = " -o " + (d / "x.inp").string();
  auto r = test::run_cli("export " + run + out);
  EXPECT_EQ(r.rc, 2) << r.out;
  for (const char* key : {"structure.lft.fibre_modulus", "structure.lft.fibre_poisson", "structure.lft.matrix_modulus",
                          "structure.lft.matrix_poisson", "structure.lft.fibre_volume_fraction"})
    EXPECT_NE(r.out.find(key), std::string::npos) << key << ": " << r.out;
  EXPECT_FALSE(fs::exists(d / "x.inp"));
  r = test::run_cli("export " + run + out + LFT_SETS + " --set structure.lft.fibre_volume_fraction=1.5");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("fibre_volume_fraction"), std::string::npos) << r.out;
  r = test::run_cli("export " + run + out + LFT_SETS + " --set structure.lft.aspect_ratio=0.5");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("structure.lft.aspect_ratio = 0.5"), std::string::npos) << r.out;
  r = test::run_cli("export " + run + out + LFT_SETS + " --frame 7");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("--frame 7"), std::string::npos) << r.out;
  r = test::run_cli("export " + run + out + LFT_SETS + " --format nastran");
  EXPECT_EQ(r.rc, 2) << r.out;
  // an output that cannot be written: exit 4 (README "Reliability")
  r = test::run_cli("export " + run + " -o " + (d / "no_such_folder" / "x.inp").string() + LFT_SETS);
  EXPECT_EQ(r.rc, 4) << r.out;
  EXPECT_NE(r.out.find("cannot be written"), std::string::npos) << r.out;
}

/// The small tray (tests/support/run_case.hpp SMALL_TRAY) formed once for the tray tests.
const fs::path& small_tray_run() {
  static const fs::path d = [] {
    const fs::path dir = work_dir("tray");
    std::string sets;
    for (const std::string& s : test::SMALL_TRAY) sets += " --set '" + s + "'";
    const auto r = test::run_cli("run " + test::scene("battery_carrier.toml") + " -o " + (dir / "run").string() + " -q --no-report" + sets);
    EXPECT_EQ(r.rc, 0) << r.out;
    return dir;
  }();
  return d;
}

/// Exports frame `frame` of the small tray (-1: the last), clamps the x = 0 plane, loads the
/// nodes of x = max with 1 N each along -z and runs ccx. Returns ccx's exit code; `out` gets
/// the export's output, `log` ccx's.
int solve_small_tray(int frame, std::string& out, std::string& log) {
  const fs::path& d = small_tray_run();
  const std::string name = "tray" + std::to_string(frame < 0 ? 99 : frame);
  const auto r = test::run_cli("export " + (d / "run").string() + (frame >= 0 ? " --frame " + std::to_string(frame) : "") +
                               " --format abaqus -o " + (d / (name + ".inp")).string() + LFT_SETS + " --set structure.lft.aspect_ratio=50");
  EXPECT_EQ(r.rc, 0) << r.out;
  out = r.out;
  // every card is defined once (the LFT below and above the fabric share one set of cards)
  {
    std::istringstream in(read_text(d / (name + ".inp")));
    std::string line;
    std::set<std::string> seen;
    while (std::getline(in, line)) {
      if (line.rfind("*MATERIAL, NAME=", 0) == 0) {
        EXPECT_TRUE(seen.insert(line).second) << "defined twice: " << line;
      }
    }
    EXPECT_GE(seen.size(), 2u);
  }
  std::ofstream f(d / (name + "_job.inp"));
  f << read_text(d / (name + ".inp")) << "*BOUNDARY\nNXMIN, 1, 3, 0.\n*STEP\n*STATIC\n*CLOAD\nNXMAX, 3, -1.\n"
    << "*NODE PRINT, NSET=NXMAX\nU\n*END STEP\n";
  f.close();
  const int rc = run_ccx(d, name + "_job");
  log = read_text(d / "ccx.log");
  if (rc == 0) {
    const auto rows = dat_block(d / (name + "_job.dat"), "displacements");
    EXPECT_FALSE(rows.empty());
    double umax = 0;
    for (const auto& row : rows) {
      for (std::size_t k = 1; k < row.size(); ++k) EXPECT_TRUE(std::isfinite(row[k]));
      umax = std::max(umax, std::abs(row.at(3)));
    }
    EXPECT_GT(umax, 0.0);
  }
  return rc;
}

TEST(StructuralCcx, SmallTrayLaminateExportSolves) {
  // Frame 0: the laminate (LFT / WFT / LFT, gmsh charge with quarter symmetry) on the tray,
  // all three layers with their cards and axes: ccx solves it.
  std::string out, log;
  EXPECT_EQ(solve_small_tray(0, out, log), 0) << out << log;
  EXPECT_EQ(out.find("inverted"), std::string::npos) << out;
}

TEST(StructuralCcx, FormedSmallTrayWithInvertedElementsIsFlaggedAndRefused) {
  // The formed small tray is not sound (core/README.md "Forming quality of the tray scenes"):
  // the export counts the elements with an inverted corner and warns, and CalculiX refuses the
  // deck with a non-positive Jacobian. When the forming becomes sound this test fails and is
  // to be turned into the solve of the formed part.
  std::string out, log;
  const int rc = solve_small_tray(-1, out, log);
  EXPECT_NE(out.find("elements have an inverted corner"), std::string::npos) << out;
  EXPECT_NE(rc, 0);
  EXPECT_NE(log.find("nonpositive jacobian"), std::string::npos) << log;
}


// ---- The load case of [structure.load] (`lamiflow structure`, reports/structural_solve.hpp)

/// The cantilever bar of plate_run formed (one frame, unmoved) with the load case given by
/// `load` (--set arguments) and the LFT's properties, solved by `lamiflow run` before its report.
/// The bar is 6 mm wide: the laminate's thickness direction (its top and bottom skins, the
/// report's plan view) is the thinnest extent (reports/metrics.hpp build_topology), which a
/// 5 x 5 section leaves open.
constexpr double W = 6.0;

fs::path loaded_bar(const std::string& name, const std::string& load, double width = W) {
  return plate_run(name, "[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]", "", LFT_SETS + load, width);
}

reports::StructuralSolution solution_of(const fs::path& d) {
  bool found = false;
  const reports::StructuralSolution s = reports::read_structural_solution((d / "run" / "structure").string(), true, found);
  EXPECT_TRUE(found) << "no " << (d / "run" / "structure" / "structure.json");
  EXPECT_TRUE(s.solved) << s.why;
  return s;
}

/// The planar-random bar's stiffness in its axes (Mori-Tanaka, exact planar A4), as the other
/// beam tests.
Matrix6 planar_bar_stiffness() {
  double A4[3][3][3][3];
  test::planar_random_a4(A4);
  return stiffness::orientation_average(stiffness::unit_cell(gf_pp(), stiffness::Model::mori_tanaka), {0.5, 0.5, 0, 0, 0, 0}, A4);
}

// Issue 18, item 6: the case's [structure.load] solved by `lamiflow run` (clamp at x = 0, 10 N
// along -z over the nodes of x = L) against the Timoshenko cantilever, and the bending stress at
// mid-span against M c / I (tolerance TOL_BEAM, as the export's beam tests); the report shows
// the load case and its two maps and loads in Chromium without an error.
TEST(StructuralLoadCase, CantileverOfTheCaseMatchesTheBeamFormulaAndIsInTheReport) {
  const fs::path d = loaded_bar("load_tip", " --set 'structure.load.clamp=[\"xmin\"]' --set 'structure.load.force=[0, 0, -10]'"
                                            " --set structure.load.force_on=xmax");
  const reports::StructuralSolution s = solution_of(d);
  EXPECT_EQ(s.clamped_nodes, 15u);
  EXPECT_EQ(s.loaded_nodes, 15u);
  EXPECT_NEAR(s.force_applied[2], -P, 1e-9);
  EXPECT_EQ(s.inverted, 0u);
  EXPECT_NE(s.load_text.find("force [0, 0, -10] N on xmax (15 nodes)"), std::string::npos) << s.load_text;
  const Matrix6 C = planar_bar_stiffness();
  const double w0 = timoshenko(C, W);
  std::printf("load case tip: %.6f mm, Timoshenko %.6f mm (%.3f %%)\n", s.load_point_displacement, w0, 100 * (s.load_point_displacement / w0 - 1));
  EXPECT_NEAR(s.load_point_displacement / w0, 1.0, TOL_BEAM);
  // Mid-span bending stress: the top row of elements (centroid 1.875 mm above the neutral axis)
  // of the element column at x = 51.25 mm: sigma = P (L - x) c / I; the shear there adds
  // 3 tau^2 with tau = 3P/(2A) (1 - (2c/H)^2) under the root.
  const double I = W * H * H * H / 12.0, c = 1.875, x = 51.25;
  const double sigma = P * (L - x) * c / I, tau = 1.5 * P / (W * H) * (1 - std::pow(2 * c / H, 2));
  const double vm0 = std::sqrt(sigma * sigma + 3 * tau * tau);
  // The element whose centroid is at (x, W/4, H/2 + c) from the bar's lower corner.
  std::size_t e = 0;
  {
    const reports::ResultsReader rr((d / "run" / "results.h5").string());
    const reports::RunContext rc = reports::make_run_context(rr);
    double lo[3] = {1e300, 1e300, 1e300}, best = 1e300;
    for (std::size_t i = 0; i < rc.reference.size(); ++i) lo[i % 3] = std::min(lo[i % 3], rc.reference[i]);
    const double want[3] = {lo[0] + x, lo[1] + W / 4, lo[2] + H / 2 + c};
    for (std::size_t k = 0; k < rc.n_elements(); ++k) {
      double dist = 0;
      for (int a = 0; a < 3; ++a) {
        double m = 0;
        for (int v = 0; v < 8; ++v) m += rc.reference[3 * static_cast<std::size_t>(rc.hexahedra[8 * k + v]) + a] / 8;
        dist += (m - want[a]) * (m - want[a]);
      }
      if (dist < best) best = dist, e = k;
    }
    ASSERT_LT(best, 1e-12) << "no element centred at the mid-span's top row";
  }
  ASSERT_LT(e, s.von_mises.size());
  std::printf("load case mid-span von Mises %.4f MPa, beam %.4f MPa (%.3f %%)\n", s.von_mises[e], vm0, 100 * (s.von_mises[e] / vm0 - 1));
  EXPECT_NEAR(s.von_mises[e] / vm0, 1.0, TOL_BEAM);
  EXPECT_GE(s.max_von_mises, s.von_mises[e]);
  // The report
  const std::string html = read_text(d / "run" / "report" / "index.html");
  EXPECT_NE(html.find("solved by CalculiX"), std::string::npos);
  EXPECT_NE(html.find("structure_displacement.png"), std::string::npos);
  EXPECT_NE(html.find("structure_von_mises.png"), std::string::npos);
  EXPECT_TRUE(fs::exists(d / "run" / "report" / "structure_displacement.png"));
  EXPECT_TRUE(fs::exists(d / "run" / "report" / "structure_von_mises.png"));
  EXPECT_TRUE(fs::exists(d / "run" / "structure" / "structure.vtu"));
  const auto load = test::load_page(d / "run" / "report" / "index.html");
  if (!load.available) GTEST_SKIP() << "chromium is not installed (scripts/setup.sh installs it)";
  EXPECT_NE(load.body_tag.find("data-report-status=\"ok\""), std::string::npos) << load.body_tag << "\n" << load.console;
  EXPECT_NE(load.body_tag.find("data-broken-images=\"0\""), std::string::npos) << load.body_tag;
}

// A symmetry set holds only the displacement normal to its face: the bar cut in half at its
// mid-width (100 x 3 x 5 mm, 40 x 1 x 4: the full bar's elements on one side of its mid-plane),
// `symmetry = ["ymin"]` and half the force, deflects as the whole bar. Tolerance 0.5 %: the two
// decks spread the tip load over their nodes evenly, which puts a different share on the
// mid-plane nodes (St. Venant: it changes the tip zone only; measured -0.001 %).
TEST(StructuralLoadCase, SymmetryPlaneHalfBarDeflectsAsTheWholeBar) {
  const std::string tip = " --set 'structure.load.clamp=[\"xmin\"]' --set structure.load.force_on=xmax";
  const fs::path whole = loaded_bar("load_whole", tip + " --set 'structure.load.force=[0, 0, -10]'");
  const fs::path half = loaded_bar("load_half", tip + " --set 'structure.load.force=[0, 0, -5]' --set 'structure.load.symmetry=[\"ymin\"]'"
                                                      " --set 'mesh.block.divisions=[40, 1, 4]'",
                                   W / 2);
  const reports::StructuralSolution sw = solution_of(whole), sh = solution_of(half);
  EXPECT_EQ(sh.symmetry_nodes, 41u * 5u);  // the nodes of y = 0
  EXPECT_EQ(sh.clamped_nodes, 2u * 5u);
  std::printf("symmetry: half bar %.6f mm, whole bar %.6f mm (%.3f %%)\n", sh.load_point_displacement, sw.load_point_displacement,
              100 * (sh.load_point_displacement / sw.load_point_displacement - 1));
  EXPECT_NEAR(sh.load_point_displacement / sw.load_point_displacement, 1.0, 0.005);
  // The mid-plane's nodes keep y (held) and move in x and z (free); the free side moves in y.
  const reports::ResultsReader rr((half / "run" / "results.h5").string());
  const reports::RunContext rc = reports::make_run_context(rr);
  double y0 = 1e300, plane_uy = 0, plane_uz = 0, free_uy = 0;
  for (std::size_t i = 0; i < rc.reference.size() / 3; ++i) y0 = std::min(y0, rc.reference[3 * i + 1]);
  for (std::size_t i = 0; i < sh.nodes; ++i) {
    const bool on_plane = std::abs(rc.reference[3 * i + 1] - y0) < 1e-9;
    (on_plane ? plane_uy : free_uy) = std::max(on_plane ? plane_uy : free_uy, std::abs(sh.displacement[3 * i + 1]));
    if (on_plane) plane_uz = std::max(plane_uz, std::abs(sh.displacement[3 * i + 2]));
  }
  EXPECT_EQ(plane_uy, 0.0);
  EXPECT_GT(plane_uz, 8.0);   // the tip of the mid-plane deflects with the bar
  EXPECT_GT(free_uy, 1e-4);   // the Poisson contraction of the free side
}

// A pressure on the top skin: the faces and their area (the bar's 100 x 6 mm top), its sign
// (onto the part: the tip goes down) and the cantilever under a uniform load q = p W:
// q L^4 / (8 E I) + q L^2 / (2 k G A) (tolerance TOL_BEAM).
TEST(StructuralLoadCase, PressureOnTheTopSkinMatchesTheUniformlyLoadedCantilever) {
  const double p = 0.02;  // MPa
  const fs::path d = loaded_bar("load_pressure", " --set 'structure.load.clamp=[\"xmin\"]' --set structure.load.pressure=0.02");
  const reports::StructuralSolution s = solution_of(d);
  EXPECT_EQ(s.pressure_faces, 80u);  // 40 x 2 top faces
  EXPECT_NEAR(s.pressure_area, L * W, 1e-9 * L * W);
  const Matrix6 S = stiffness::inverse(planar_bar_stiffness());
  const double E = 1.0 / S[0], G = 1.0 / S[28], I = W * H * H * H / 12.0, q = p * W;
  const double w0 = q * std::pow(L, 4) / (8 * E * I) + q * L * L / (2 * 5.0 / 6.0 * G * W * H);
  // the tip: the largest displacement, along -z
  const double w = s.max_displacement;
  const double uz = s.displacement[3 * s.max_displacement_node + 2];
  std::printf("pressure cantilever: tip %.6f mm, closed form %.6f mm (%.3f %%)\n", w, w0, 100 * (w / w0 - 1));
  EXPECT_LT(uz, 0.0) << "a positive pressure on the top pushes the part down";
  EXPECT_NEAR(w / w0, 1.0, TOL_BEAM);
}

// Bad input of `lamiflow structure`: no load case, supports without a load, a set name outside
// the six (the case's own check of the key), an empty set; each exits 2 naming the key.
TEST(StructuralLoadCase, BadLoadCasesNameTheKey) {
  const fs::path d = plate_run("load_bad", "[0.5, 0.5, 0.0, 0.0, 0.0, 0.0]");
  const std::string run = (d / "run").string();
  auto r = test::run_cli("structure " + run + LFT_SETS);
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("[structure.load]"), std::string::npos) << r.out;
  r = test::run_cli("structure " + run + LFT_SETS + " --set 'structure.load.clamp=[\"xmin\"]'");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("structure.load.force"), std::string::npos) << r.out;
  r = test::run_cli("structure " + run + LFT_SETS + " --set 'structure.load.clamp=[\"left\"]' --set 'structure.load.force=[0, 0, -1]'");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("structure.load.clamp"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("left"), std::string::npos) << r.out;
  r = test::run_cli("structure " + run + " --set 'structure.load.clamp=[\"xmin\"]' --set 'structure.load.force=[0, 0, -1]'");
  EXPECT_EQ(r.rc, 2) << r.out;  // the LFT's properties are missing
  EXPECT_NE(r.out.find("structure.lft.fibre_modulus"), std::string::npos) << r.out;
  // `lamiflow run` of a case with a load case that cannot be solved refuses it before the run.
  r = test::run_cli("run " + (d / "plate.toml").string() + " -o " + (d / "never").string() +
                    " -q --set 'structure.load.clamp=[\"xmin\"]' --set 'structure.load.force=[0, 0, -1]'");
  EXPECT_EQ(r.rc, 2) << r.out;
  EXPECT_NE(r.out.find("structural load case ([structure.load]) needs the LFT's fibre and matrix properties"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(d / "never" / "results.h5"));
}

// The formed small tray cannot be solved (its inverted elements, FormedSmallTrayWith...):
// `lamiflow structure` exits 3 with CalculiX's message, and the report says so in its
// structure section instead of showing maps.
TEST(StructuralLoadCase, RefusedFormedPartIsReportedNotDrawn) {
  const fs::path& d = small_tray_run();
  const std::string run = (d / "run").string();
  const auto r = test::run_cli("structure " + run + LFT_SETS + " --set structure.lft.aspect_ratio=50" +
                               " --set 'structure.load.clamp=[\"xmax\"]' --set 'structure.load.symmetry=[\"xmin\", \"ymin\"]'"
                               " --set structure.load.pressure=0.01");
  EXPECT_EQ(r.rc, 3) << r.out;
  EXPECT_NE(r.out.find("not solved: CalculiX refused the deck"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("nonpositive jacobian"), std::string::npos) << r.out;
  const auto rep = test::run_cli("report " + run + " --no-vtk --no-view3d");
  EXPECT_EQ(rep.rc, 0) << rep.out;
  const std::string html = read_text(d / "run" / "report" / "index.html");
  EXPECT_NE(html.find("not solved: CalculiX refused the deck"), std::string::npos);
  EXPECT_EQ(html.find("structure_von_mises.png"), std::string::npos);
}

}  // namespace
}  // namespace lamiflow
