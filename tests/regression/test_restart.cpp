/// `lamiflow run --restart RUN_DIR` (README "Reliability", reports/README.md "Restart"): a run
/// stopped by SIGINT, or killed by SIGKILL at seeded random points of its steps and writes,
/// and then restarted, ends with the results of the uninterrupted run (every frame, every
/// history series, summary.json; 1e-9 relative), and the restarts that are refused.
/// Kills come from the fault points of reports/file_io.hpp (LAMIFLOW_FAULT_KILL), so that each
/// case is the same on every machine.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "reports/results_file.hpp"
#include "tests/support/cli.hpp"
#include "tests/support/results_compare.hpp"
#include "tests/support/subprocess.hpp"

namespace fs = std::filesystem;
using lamiflow::test::Cmd;
using lamiflow::test::compare_runs;
using lamiflow::test::read_text;
using lamiflow::test::run_cli;
using lamiflow::test::RunDifference;
using lamiflow::test::shell;

namespace {

std::string scene(const std::string& n) { return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/scenes/" + n; }

fs::path fresh_dir(const std::string& name) { return lamiflow::test::fresh_dir("restart", name); }

// A disk squeezed between rigid planes (1.7 s): contact with friction on the lower mold, a
// press held at its capacity, the penalty adapted (kappa_mode limit), dynamic mass scaling.
const std::string k_disk = scene("disk_flow.toml") +
                           " --set press.final_gap=4 --set 'tools[0].friction=0.3' --set materials.lft.kappa_mode=limit"
                           " --set materials.lft.volume_tolerance=0.0005 --set press.capacity=300 --set output.frames=12"
                           " --set press.dwell=0.2";

// One element (0.1 s): dynamic mass scaling, 20 frames.
const std::string k_element = scene("single_element.toml") + " --set time.mass_scaling=dynamic --set output.frames=20";

// `lamiflow run ARGS -o DIR -q --no-report` under LAMIFLOW_FAULT_KILL=fault (none: "").
int run_with_fault(const std::string& args, const fs::path& dir, const std::string& fault) {
  const std::string env = fault.empty() ? "" : "LAMIFLOW_FAULT_KILL=" + fault + " ";
  return shell(env + "exec " + std::string(LAMIFLOW_BINARY) + " run " + args + " -o " + dir.string() + " -q --no-report",
               dir.string() + ".log");
}

int restart_with_fault(const fs::path& dir, const std::string& fault) {
  const std::string env = fault.empty() ? "" : "LAMIFLOW_FAULT_KILL=" + fault + " ";
  return shell(env + "exec " + std::string(LAMIFLOW_BINARY) + " run --restart " + dir.string() + " -q --no-report",
               dir.string() + ".restart.log");
}

// Every frame and series of a killed run's file can be read, and its positions are finite.
void expect_readable(const fs::path& dir, const std::string& what) {
  try {
    const lamiflow::reports::ResultsReader r((dir / "results.h5").string());
    EXPECT_EQ(r.status(), "running") << what;
    for (int k = 0; k < r.frame_count(); ++k)
      for (double v : r.frame_field(k, "positions")) ASSERT_TRUE(std::isfinite(v)) << what << ": frame " << k;
    for (const std::string& n : r.history_names()) r.history(n);
    r.restart_mark();
  } catch (const std::exception& e) {
    ADD_FAILURE() << what << ": " << e.what();
  }
}

void expect_same(const fs::path& ref, const fs::path& run, const std::string& what) {
  const RunDifference d = compare_runs(ref, run);
  EXPECT_EQ(d.mismatch, "") << what;
  EXPECT_LE(d.max_rel, 1e-9) << what << ": at " << d.where;
  std::printf("%s: max relative difference to the uninterrupted run %.3g%s%s\n", what.c_str(), d.max_rel,
              d.where.empty() ? "" : " at ", d.where.c_str());
}

}  // namespace

TEST(Restart, SigintThenRestartEndsAsTheUninterruptedRun) {
  const fs::path ref = fresh_dir("sigint_ref"), d = fresh_dir("sigint");
  ASSERT_EQ(run_with_fault(k_disk, ref, ""), 0) << read_text(ref.string() + ".log");
  const std::size_t samples = lamiflow::reports::ResultsReader((ref / "results.h5").string()).history("time").size();
  // SIGINT (the app's handler, as from Ctrl-C) at 40 % of the history samples.
  ASSERT_EQ(run_with_fault(k_disk, d, "history:" + std::to_string(2 * samples / 5) + ":INT"), 130)
      << read_text(d.string() + ".log");
  {
    const lamiflow::reports::ResultsReader r((d / "results.h5").string());
    EXPECT_EQ(r.status(), "interrupted");
    EXPECT_GE(r.restart_mark().slot, 0);
    EXPECT_LT(r.frame_count(), 13);
  }
  const Cmd c = run_cli("run --restart " + d.string() + " --no-report");
  ASSERT_EQ(c.rc, 0) << c.out;
  EXPECT_NE(c.out.find("restart: "), std::string::npos) << c.out;
  const lamiflow::reports::ResultsReader r((d / "results.h5").string());
  EXPECT_EQ(r.status(), "completed");
  EXPECT_EQ(r.attribute("status_message"), "");
  EXPECT_NE(r.attribute("restarts"), "");
  EXPECT_NE(read_text(d / "summary.json").find("\"status\": \"completed\""), std::string::npos);
  expect_same(ref, d, "SIGINT at sample " + std::to_string(2 * samples / 5));
  // The figures the issue names, apart: final positions, press force, A, energies.
  const lamiflow::reports::ResultsReader a((ref / "results.h5").string());
  const int last = a.frame_count() - 1;
  EXPECT_EQ(a.frame_field(last, "positions"), r.frame_field(last, "positions"));
  EXPECT_EQ(a.frame_field(last, "orientation"), r.frame_field(last, "orientation"));
  for (const char* h : {"press_force", "kinetic_energy", "internal_energy", "external_work", "kappa_mean", "added_mass_ratio"})
    EXPECT_EQ(a.history(h), r.history(h)) << h;
}

TEST(Restart, SigkillAtTwentyRandomPointsRestartsToTheUninterruptedResult) {
  const fs::path ref = fresh_dir("kill_ref");
  ASSERT_EQ(run_with_fault(k_element, ref, ""), 0) << read_text(ref.string() + ".log");
  const long samples = static_cast<long>(lamiflow::reports::ResultsReader((ref / "results.h5").string()).history("time").size());
  // Calls of each fault point in the uninterrupted run: a history sample every step of the
  // sampling interval, 21 frames, 20 restart states (after every frame but the last), the
  // history written with each frame and each restart state.
  struct Point {
    const char* name;
    long calls;
  };
  const Point points[] = {{"history", samples}, {"frame", 21}, {"restart", 20}, {"history_write", 41}};
  std::mt19937 rng(17);
  int restarted = 0, refused = 0;
  for (int i = 0; i < 20; ++i) {
    // Half of the kills at a step (a history sample), the others inside a write.
    const Point& p = i % 2 == 0 ? points[0] : points[1 + (i / 2) % 3];
    const long at = std::uniform_int_distribution<long>(1, p.calls)(rng);
    const std::string fault = std::string(p.name) + ":" + std::to_string(at);
    const fs::path d = fresh_dir("kill_" + std::to_string(i));
    ASSERT_EQ(run_with_fault(k_element, d, fault), 137) << fault << ": " << read_text(d.string() + ".log");
    expect_readable(d, fault);
    const bool restartable = lamiflow::reports::ResultsReader((d / "results.h5").string()).restart_mark().slot >= 0;
    if (!restartable) {
      // Killed before its first restart state was complete: refused, and said why.
      EXPECT_EQ(restart_with_fault(d, ""), 2) << fault;
      EXPECT_NE(read_text(d.string() + ".restart.log").find("no restart state"), std::string::npos) << fault;
      ++refused;
      continue;
    }
    // Every fourth restart is killed as well (unless it ends first), and restarted once more.
    int rc = 137;
    if (i % 4 == 1) {
      const long again = std::uniform_int_distribution<long>(1, samples / 2)(rng);
      rc = restart_with_fault(d, "history:" + std::to_string(again));
      ASSERT_TRUE(rc == 137 || rc == 0) << fault << ", then history:" << again << ": " << rc;
      if (rc == 137) expect_readable(d, fault + ", restarted, killed again at history:" + std::to_string(again));
    }
    if (rc == 137) ASSERT_EQ(restart_with_fault(d, ""), 0) << fault << ": " << read_text(d.string() + ".restart.log");
    expect_same(ref, d, "SIGKILL at " + fault);
    ++restarted;
  }
  EXPECT_GE(restarted, 15);
  std::printf("%d killed runs restarted to the uninterrupted result, %d refused (killed before their first restart state)\n",
              restarted, refused);
}

TEST(Restart, RefusesWhatCannotBeContinued) {
  // No folder, no results.
  Cmd c = run_cli("run --restart " + fresh_dir("none").string());
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find("no such folder"), std::string::npos) << c.out;
  // A completed run.
  const fs::path done = fresh_dir("completed");
  ASSERT_EQ(run_with_fault(k_element, done, ""), 0);
  c = run_cli("run --restart " + done.string());
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find((done / "results.h5").string() + ": the run completed"), std::string::npos) << c.out;
  // Killed before its first frame: no restart state.
  const fs::path early = fresh_dir("early");
  ASSERT_EQ(run_with_fault(k_element, early, "history:1"), 137);
  c = run_cli("run --restart " + early.string());
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find("no restart state"), std::string::npos) << c.out;
  // A case that does not match: resolved.toml changed after the run started.
  const fs::path edited = fresh_dir("edited");
  ASSERT_EQ(run_with_fault(k_element, edited, "history:300"), 137);
  {
    std::string text = read_text(edited / "resolved.toml");
    text += "\n# edited\n";
    std::ofstream(edited / "resolved.toml") << text;
  }
  c = run_cli("run --restart " + edited.string());
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find("resolved.toml: the case does not match"), std::string::npos) << c.out;
  // A run that failed on an instability would fail again.
  const fs::path unstable = fresh_dir("unstable");
  const Cmd u = run_cli("run " + scene("block25.toml") + " -o " + unstable.string() +
                        " -q --no-report --set time.mass_scaling=off --set time.safety=30 --set time.end_time=2e-6 --set output.frames=1000");
  ASSERT_EQ(u.rc, 3) << u.out;
  c = run_cli("run --restart " + unstable.string());
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find("failed on an instability"), std::string::npos) << c.out;
  // Options that would change the run, or its folder.
  const fs::path killed = fresh_dir("options");
  ASSERT_EQ(run_with_fault(k_element, killed, "history:300"), 137);
  for (const std::string& extra : {scene("single_element.toml"), std::string("--set time.end_time=1"), std::string("--overwrite"),
                                   std::string("-o ") + fresh_dir("elsewhere").string()}) {
    c = run_cli("run --restart " + killed.string() + " " + extra);
    EXPECT_EQ(c.rc, 2) << extra << ": " << c.out;
  }
  // Neither a case nor --restart.
  EXPECT_EQ(run_cli("run").rc, 2);
  // -o onto another run names both ways on.
  c = run_cli("run " + scene("single_element.toml") + " -o " + killed.string());
  EXPECT_EQ(c.rc, 2) << c.out;
  EXPECT_NE(c.out.find("--restart"), std::string::npos) << c.out;
  // The refusals left the killed run as it was: it still restarts.
  c = run_cli("run --restart " + killed.string() + " -q --no-report");
  EXPECT_EQ(c.rc, 0) << c.out;
}

TEST(Restart, RunStoppedByAFullDiskContinuesOnceThereIsRoom) {
  const std::string args = scene("single_element.toml") + " --set output.frames=100";
  const fs::path ref = fresh_dir("full_ref"), d = fresh_dir("full");
  ASSERT_EQ(run_with_fault(args, ref, ""), 0);
  // A file size limit of 400 KiB stops the run with exit 4 after some 30 frames.
  const int rc = shell("bash -c 'trap \"\" XFSZ; ulimit -f 400; exec " + std::string(LAMIFLOW_BINARY) + " run " + args +
                           " -o " + d.string() + " -q --no-report'",
                       d.string() + ".log");
  ASSERT_EQ(rc, 4) << read_text(d.string() + ".log");
  {
    const lamiflow::reports::ResultsReader r((d / "results.h5").string());
    EXPECT_EQ(r.status(), "failed");
    ASSERT_TRUE(r.has_failure());
    EXPECT_EQ(r.failure().kind, "io");
  }
  ASSERT_EQ(restart_with_fault(d, ""), 0) << read_text(d.string() + ".restart.log");
  const lamiflow::reports::ResultsReader r((d / "results.h5").string());
  EXPECT_FALSE(r.has_failure());
  EXPECT_EQ(r.status(), "completed");
  expect_same(ref, d, "full disk, then restart");
}
