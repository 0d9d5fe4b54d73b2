/// The lamiflow executable end to end: outputs of a run, exit codes, bad input, an unstable
/// run that keeps its last good frame, --help on every command.
#include "tests/support/cli.hpp"
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <unistd.h>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "reports/results_file.hpp"

namespace fs = std::filesystem;

namespace {

using lamiflow::test::Cmd;
Cmd run(const std::string& args) { return lamiflow::test::run_cli(args); }

std::string scene(const std::string& n) { return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/scenes/" + n; }

fs::path fresh_dir(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("lamiflow_cli_" + name);
  fs::remove_all(d);
  return d;
}

}  // namespace


TEST(Cli, RunWritesResolvedCaseResultsSummaryAndReport) {
  const fs::path d = fresh_dir("run");
  const Cmd c = run("run " + scene("single_element.toml") + " -o " + d.string() + " --set time.end_time=0.1");
  ASSERT_EQ(c.rc, 0) << c.out;
  for (const char* f : {"resolved.toml", "results.h5", "summary.json", "report/index.html", "report/history.csv"})
    EXPECT_TRUE(fs::exists(d / f)) << f;
  lamiflow::reports::ResultsReader r((d / "results.h5").string());
  EXPECT_EQ(r.frame_count(), 11);
  EXPECT_NEAR(r.frame_time(10), 0.1, 1e-12);
  EXPECT_EQ(r.mesh_hexahedra().size(), 8u);
  for (const char* h : {"time", "dt", "kinetic_energy", "internal_energy", "viscous_dissipation", "hourglass_energy",
                        "external_work", "added_mass_ratio", "gap", "press_force"}) {
    const auto v = r.history(h);
    EXPECT_FALSE(v.empty()) << h;
  }
  EXPECT_GT(r.history("press_force").back(), 0.0);  // compression positive
  std::ifstream res(d / "resolved.toml");
  std::stringstream ss;
  ss << res.rdbuf();
  EXPECT_NE(ss.str().find("end_time = 0.1"), std::string::npos);
  // The resolved case runs as it is.
  const Cmd c2 = run("check " + (d / "resolved.toml").string());
  EXPECT_EQ(c2.rc, 0) << c2.out;
}

TEST(Cli, BadInputExitsTwoWithFileKeyValueAndRange) {
  const Cmd c = run("run " + scene("single_element.toml") + " -o " + fresh_dir("bad").string() + " --set materials.lft.eta_S=-2");
  EXPECT_EQ(c.rc, 2);
  EXPECT_NE(c.out.find("single_element.toml"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("materials.lft.eta_S = -2"), std::string::npos) << c.out;
  EXPECT_NE(c.out.find("(0, inf)"), std::string::npos) << c.out;
  const Cmd c2 = run("check " + scene("single_element.toml") + " --set bc[0].nodes=top");
  EXPECT_EQ(c2.rc, 2);
  EXPECT_NE(c2.out.find("node set 'top' does not exist"), std::string::npos) << c2.out;
  // Infinite values and bad --set indices: bad input, in check and run alike.
  for (const char* cmd : {"check ", "run "}) {
    const std::string out = std::string(cmd) == "run " ? " -o " + fresh_dir("inf").string() : "";
    const Cmd c3 = run(std::string(cmd) + scene("single_element.toml") + out + " --set time.end_time=inf");
    EXPECT_EQ(c3.rc, 2) << c3.out;
    EXPECT_NE(c3.out.find("single_element.toml (from --set): time.end_time = inf s is not admissible: range [0, inf)"), std::string::npos) << c3.out;
  }
  const Cmd c4 = run("check " + scene("single_element.toml") + " --set bc[x].velocity=-1");
  EXPECT_EQ(c4.rc, 2);
  EXPECT_NE(c4.out.find("the index of bc[x] must be a whole number"), std::string::npos) << c4.out;
}

TEST(Cli, UnstableRunStopsAndKeepsItsLastGoodFrame) {
  const fs::path d = fresh_dir("unstable");
  const Cmd c = run("run " + scene("block25.toml") + " -o " + d.string() +
                    " --set time.mass_scaling=off --set time.safety=30 --set time.end_time=2e-6 --set output.frames=1000");
  EXPECT_EQ(c.rc, 3) << c.out;
  EXPECT_NE(c.out.find("step"), std::string::npos);
  lamiflow::reports::ResultsReader r((d / "results.h5").string());
  ASSERT_TRUE(r.has_failure());
  const auto f = r.failure();
  EXPECT_GE(f.step, 1);
  EXPECT_GE(f.element, 0);
  ASSERT_GE(r.frame_count(), 1);
  // The frames that were written are finite: the last good state is kept.
  const auto pos = r.frame_field(r.frame_count() - 1, "positions");
  for (double v : pos) ASSERT_TRUE(std::isfinite(v));
  EXPECT_LE(r.frame_time(r.frame_count() - 1), f.time);
}

TEST(Cli, EveryCommandHasHelp) {
  for (const char* c : {"", "run", "check", "help", "report", "history", "geometry", "orientation", "bench", "bench kernel", "bench squeeze", "bench carrier"}) {
    const Cmd h = run(std::string(c) + " --help");
    EXPECT_EQ(h.rc, 0) << c;
    EXPECT_NE(h.out.find("Usage"), std::string::npos) << c;
  }
}

TEST(Cli, HistoryPrintsTheChosenColumnsAsCsv) {
  const fs::path d = fresh_dir("history");
  ASSERT_EQ(run("run " + scene("single_element.toml") + " -o " + d.string() + " --no-report -q --set time.end_time=0.05").rc, 0);
  lamiflow::reports::ResultsReader r((d / "results.h5").string());
  const std::vector<double> gap = r.history("gap");
  const Cmd c = run("history " + d.string() + " -c time,gap --every 2");
  ASSERT_EQ(c.rc, 0) << c.out;
  std::istringstream in(c.out);
  std::string line;
  std::getline(in, line);
  EXPECT_EQ(line, "time,gap");
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    const double g = std::stod(line.substr(line.find(',') + 1));
    EXPECT_NEAR(g, gap[2 * rows], 1e-8 * std::abs(gap[2 * rows]) + 1e-12) << rows;
    ++rows;
  }
  EXPECT_EQ(rows, (gap.size() + 1) / 2);
  const Cmd bad = run("history " + d.string() + " -c no_such_history");
  EXPECT_EQ(bad.rc, 2);
  EXPECT_NE(bad.out.find("no history 'no_such_history'"), std::string::npos) << bad.out;
}

TEST(Cli, GeometryWritesMshStlAndVtu) {
  const fs::path d = fresh_dir("geometry");
  const Cmd c = run("geometry " + scene("battery_carrier.toml") + " -o " + d.string() +
                    " --set tray.mesh_size=80 --set charges[0].mesh_size=50 --set mesh.charge.symmetry=\"quarter\"");
  ASSERT_EQ(c.rc, 0) << c.out;
  for (const char* f : {"charge.msh", "charge.vtu", "lower_mold.msh", "lower_mold.stl", "lower_mold.vtu", "upper_mold.vtu"})
    EXPECT_GT(fs::exists(d / f) ? fs::file_size(d / f) : 0u, 1000u) << f;
}

TEST(Cli, OrientationToolWritesCsv) {
  const Cmd c = run("orientation --L \"0 1 0 0 0 0 0 0 0\" --A0 \"0.5 0.5 0 0 0 0\" --t-end 1 --samples 4");
  ASSERT_EQ(c.rc, 0) << c.out;
  EXPECT_EQ(c.out.rfind("t,A11,A22,A33,A12,A13,A23\n", 0), 0u);
  EXPECT_EQ(std::count(c.out.begin(), c.out.end(), '\n'), 6);
}

TEST(Cli, BadCommandLinesExitTwoAndHelpExitsZero) {
  // CLI11's own codes (105-114) are mapped to 2, bad input (README "Reliability").
  for (const std::string& args : std::vector<std::string>{"", "run", "nosuchcommand", "run /no/such/case.toml", "run " + scene("single_element.toml") + " --no-such-option",
                                 "history", "bench kernel --steps x", "report --width 10 /tmp"}) {
    const Cmd c = run(args);
    EXPECT_EQ(c.rc, 2) << args << ": " << c.out;
  }
  EXPECT_EQ(run("--help").rc, 0);
  EXPECT_EQ(run("run --help").rc, 0);
  EXPECT_EQ(run("--version").rc, 0);
}

TEST(Cli, OutputFolderOfAnotherRunIsRefusedUnlessOverwrite) {
  const fs::path d = fresh_dir("overwrite");
  ASSERT_EQ(run("run " + scene("single_element.toml") + " -o " + d.string() + " -q --set time.end_time=0.05").rc, 0);
  ASSERT_TRUE(fs::exists(d / "report" / "index.html"));
  ASSERT_TRUE(fs::exists(d / "results.pvd"));
  ASSERT_TRUE(fs::exists(d / "vtk"));
  std::ofstream(d / "notes.txt") << "mine\n";
  const auto stamp = fs::last_write_time(d / "results.h5");
  const Cmd again = run("run " + scene("single_element.toml") + " -o " + d.string() + " -q --no-report");
  EXPECT_EQ(again.rc, 2) << again.out;
  EXPECT_NE(again.out.find("holds another run"), std::string::npos) << again.out;
  EXPECT_NE(again.out.find("--overwrite"), std::string::npos) << again.out;
  EXPECT_EQ(fs::last_write_time(d / "results.h5"), stamp);  // untouched
  // --overwrite clears the old run's files first: no stale report, VTK files or collection.
  const Cmd over = run("run " + scene("single_element.toml") + " -o " + d.string() + " -q --no-report --overwrite");
  ASSERT_EQ(over.rc, 0) << over.out;
  EXPECT_FALSE(fs::exists(d / "report"));
  EXPECT_FALSE(fs::exists(d / "vtk"));
  EXPECT_FALSE(fs::exists(d / "results.pvd"));
  EXPECT_TRUE(fs::exists(d / "summary.json"));
  EXPECT_TRUE(fs::exists(d / "notes.txt"));  // not a run's file: kept
  // A folder with other files only is no run: used as it is.
  const fs::path d2 = fresh_dir("overwrite_other");
  fs::create_directories(d2);
  std::ofstream(d2 / "notes.txt") << "mine\n";
  EXPECT_EQ(run("run " + scene("single_element.toml") + " -o " + d2.string() + " -q --no-report --set time.end_time=0.05").rc, 0);
}

TEST(Cli, ExitCodesOfTheRunCommand) {
  // 0 done, 2 bad input, 3 instability; 4 (a failed write) and 130 (SIGINT/SIGTERM) in
  // tests/regression/test_faults.cpp.
  EXPECT_EQ(run("run " + scene("single_element.toml") + " -o " + fresh_dir("codes0").string() + " -q --no-report --set time.end_time=0.05").rc, 0);
  EXPECT_EQ(run("run " + scene("single_element.toml") + " -o " + fresh_dir("codes2").string() + " -q --set time.end_time=-1").rc, 2);
  const fs::path d = fresh_dir("codes3");
  const Cmd c = run("run " + scene("block25.toml") + " -o " + d.string() +
                    " --set time.mass_scaling=off --set time.safety=30 --set time.end_time=2e-6 --set output.frames=1000");
  EXPECT_EQ(c.rc, 3) << c.out;
  lamiflow::reports::ResultsReader r((d / "results.h5").string());
  EXPECT_EQ(r.status(), "failed");
  EXPECT_EQ(r.failure().kind, "instability");
  EXPECT_NE(c.out.find("not feasible"), std::string::npos) << c.out;  // an instability is an outcome, not "not determined"
}
