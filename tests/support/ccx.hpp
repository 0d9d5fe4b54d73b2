#pragma once
/// \file ccx.hpp
/// Test support for the CalculiX tests (tests/verification/test_structural_ccx.cpp and
/// test_structural_map.cpp): a lamiflow run of an unmoved LFT bar, ccx on a deck, and the
/// cantilever solve of a deck. ccx is the one found when the build was configured
/// (LAMIFLOW_CCX, tests/CMakeLists.txt).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <string>

#include <fmt/format.h>

#include "reports/structural_solve.hpp"
#include "tests/support/cli.hpp"
#include "tests/support/subprocess.hpp"

namespace lamiflow::test {

/// A lamiflow run into D/run of a 100 x `width` x 5 mm LFT bar (40 x 2 x 4 elements) that does
/// not move: one frame, orientation A0; `material` replaces the LFT material table when given;
/// `run_args` go to `lamiflow run`.
inline void run_unmoved_bar(const std::filesystem::path& d, const std::string& A0, const std::string& material = "",
                            const std::string& run_args = " --no-report", double width = 5.0) {
  std::ofstream(d / "plate.toml") << "[case]\ntitle = \"cantilever plate\"\n"
                                     "[mesh]\ntype = \"block\"\n[mesh.block]\nsize = [100.0, " << width
                                  << ", 5.0]\ndivisions = [40, 2, 4]\nstack_axis = \"z\"\n"
                                  << (material.empty() ? "[materials.lft]\ntype = \"suspension\"\nclosure = \"quadratic\"\naspect_ratio = 50\nA0 = " + A0 + "\n"
                                                       : material)
                                  << "[[bc]]\ntype = \"fixed\"\nnodes = \"all\"\ncomponents = [\"x\", \"y\", \"z\"]\n"
                                     "[time]\nend_time = 1e-6\ntarget_dt = 1e-7\nmass_scaling = \"fixed\"\n[output]\nframes = 1\n";
  const auto r = run_cli("run " + (d / "plate.toml").string() + " -o " + (d / "run").string() + " -q" + run_args);
  EXPECT_EQ(r.rc, 0) << r.out;
}

/// Runs ccx on DIR/JOB.inp (one thread); returns its exit code (the log in DIR/ccx.log).
inline int run_ccx(const std::filesystem::path& dir, const std::string& job) {
  const std::string ccx = LAMIFLOW_CCX;
  if (ccx.empty()) {
    ADD_FAILURE() << "ccx (CalculiX) was not found when the build was configured: install the Debian package "
                     "calculix-ccx (bash scripts/setup.sh) and configure again";
    return -1;
  }
  const std::string cmd = "cd " + dir.string() + " && OMP_NUM_THREADS=1 " + ccx + " -i " + job + " > ccx.log 2>&1";
  const int st = std::system(cmd.c_str());
  return WEXITSTATUS(st);
}

struct CantileverTip {
  double w = NAN;         ///< mm, mean deflection of the loaded nodes along -z
  std::size_t nodes = 0;  ///< nodes of NXMAX
};

/// Clamps NXMIN of D/DECK (`dofs`: the held DOFs, "1, 3" for solids), loads the nodes of NXMAX
/// with `force` N along -z spread evenly over them, solves D/JOB.inp with ccx and returns the
/// mean tip deflection.
inline CantileverTip cantilever_tip_of_deck(const std::filesystem::path& d, const std::string& deck, const std::string& job, double force,
                                            const std::string& dofs = "1, 3") {
  const std::string inp = read_text(d / deck);
  std::smatch m;
  EXPECT_TRUE(std::regex_search(inp, m, std::regex(R"(\*NSET, NSET=NXMAX\n([0-9, \n]*))")));
  CantileverTip tip;
  {
    std::istringstream ss(m[1].str());
    std::string tok;
    while (std::getline(ss, tok, ',')) tip.nodes += tok.find_first_of("0123456789") != std::string::npos;
  }
  std::ofstream f(d / (job + ".inp"));
  f << inp << "*BOUNDARY\nNXMIN, " << dofs << ", 0.\n*STEP\n*STATIC\n*CLOAD\n" << fmt::format("NXMAX, 3, {:.12g}\n", -force / tip.nodes)
    << "*NODE PRINT, NSET=NXMAX\nU\n*END STEP\n";
  f.close();
  EXPECT_EQ(run_ccx(d, job), 0) << read_text(d / "ccx.log");
  const auto rows = reports::ccx_dat_block((d / (job + ".dat")).string(), "displacements");
  EXPECT_EQ(rows.size(), tip.nodes);
  double s = 0;
  for (const auto& row : rows) s += row.at(3);
  if (!rows.empty()) tip.w = -s / static_cast<double>(rows.size());
  return tip;
}

}  // namespace lamiflow::test
