/// Fault injection on `lamiflow run` (README "Reliability"): a full disk (a file size limit in
/// a subprocess), SIGINT, SIGTERM and SIGKILL during a run, output files that cannot be
/// written. Each run is a single element, so that every test takes a few seconds.
#include "tests/support/cli.hpp"
#include "tests/support/subprocess.hpp"
#include <gtest/gtest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>

#include "reports/results_file.hpp"

namespace fs = std::filesystem;

namespace {

using lamiflow::test::Cmd;
using lamiflow::test::run_cli;

std::string scene(const std::string& n) { return std::string(LAMIFLOW_SOURCE_DIR) + "/templates/scenes/" + n; }

fs::path fresh_dir(const std::string& name) { return lamiflow::test::fresh_dir("faults", name); }

using lamiflow::test::read_text;
using lamiflow::test::shell;

// A run of about a minute (10^7 steps of one element, a frame every 10^4 steps) in the
// background: the tests stop it long before its end.
struct Background : lamiflow::test::Background {
  Background(const std::string& name, const std::string& extra)
      : lamiflow::test::Background(fresh_dir(name), scene("single_element.toml") +
                                                        " -q --set bc[3].velocity=-1e-4 --set time.end_time=1000 "
                                                        "--set output.frames=1000 " + extra) {}
};

}  // namespace

TEST(Faults, FullDiskStopsTheRunWithExitFourAndAReadableFile) {
  // 200 KiB: no room for the first history; 400 KiB: the run stops after some 40 frames.
  for (const int kib : {200, 400}) {
    const fs::path d = fresh_dir("full_" + std::to_string(kib));
    const fs::path log = d.string() + ".log";
    const int rc = shell("bash -c 'trap \"\" XFSZ; ulimit -f " + std::to_string(kib) + "; exec " + LAMIFLOW_BINARY + " run " +
                             scene("single_element.toml") + " -o " + d.string() + " -q --set output.frames=100'",
                         log);
    const std::string out = read_text(log);
    ASSERT_EQ(rc, 4) << kib << ": " << out;
    EXPECT_NE(out.find("results.h5"), std::string::npos) << out;
    EXPECT_NE(out.find("not written"), std::string::npos) << out;
    EXPECT_NE(out.find("disk full or file size limit"), std::string::npos) << out;
    EXPECT_FALSE(fs::exists(d / "summary.json"));
    lamiflow::reports::ResultsReader r((d / "results.h5").string());
    EXPECT_EQ(r.status(), "failed");
    ASSERT_TRUE(r.has_failure());
    EXPECT_EQ(r.failure().kind, "io");
    EXPECT_NE(r.failure().message.find("not written"), std::string::npos);
    ASSERT_GE(r.frame_count(), 1);
    EXPECT_LT(r.frame_count(), 101);
    for (int k = 0; k < r.frame_count(); ++k)
      for (double v : r.frame_field(k, "positions")) ASSERT_TRUE(std::isfinite(v)) << k;
    if (kib == 400) {
      EXPECT_GE(r.frame_count(), 10);
      EXPECT_GE(r.history("time").size(), 10u);
    }
  }
}

TEST(Faults, FullDiskWithoutTheRoomCheckStillExitsFourWithoutACrash) {
  // The writer's room check off: HDF5 itself fails. The file may then be damaged (the room
  // check is what keeps it readable), but the run must end with an error, not a signal.
  const fs::path d = fresh_dir("full_unchecked");
  const fs::path log = d.string() + ".log";
  const int rc = shell("LAMIFLOW_RESULTS_ROOM_CHECK=off bash -c 'trap \"\" XFSZ; ulimit -f 300; exec " +
                           std::string(LAMIFLOW_BINARY) + " run " + scene("single_element.toml") + " -o " + d.string() +
                           " -q --set output.frames=100'",
                       log);
  const std::string out = read_text(log);
  EXPECT_EQ(rc, 4) << out;
  EXPECT_NE(out.find("File too large"), std::string::npos) << out;
}

TEST(Faults, SigintEndsTheRunCleanlyWithTheLastFrameAndStatusInterrupted) {
  Background run("sigint", "");
  ASSERT_TRUE(run.wait_frames(3)) << read_text(run.log);
  ::kill(run.pid, SIGINT);
  const int rc = run.wait();
  const std::string out = read_text(run.log);
  ASSERT_EQ(rc, 130) << out;
  EXPECT_NE(out.find("interrupted: SIGINT"), std::string::npos) << out;
  lamiflow::reports::ResultsReader r((run.dir / "results.h5").string());
  EXPECT_EQ(r.status(), "interrupted");
  EXPECT_NE(r.attribute("status_message").find("stopped on request"), std::string::npos);
  EXPECT_FALSE(r.has_failure());
  const int n = r.frame_count();
  ASSERT_GE(n, 3);
  EXPECT_LT(n, 1001);
  // The last frame is the state where the run stopped: the time of the last history sample.
  EXPECT_DOUBLE_EQ(r.frame_time(n - 1), r.history("time").back());
  EXPECT_LT(r.frame_time(n - 1), 999.0);
  EXPECT_NE(read_text(run.dir / "summary.json").find("\"status\": \"interrupted\""), std::string::npos);
  const std::string html = read_text(run.dir / "report" / "index.html");
  EXPECT_NE(html.find("NOT DETERMINED: the run was interrupted"), std::string::npos);
  EXPECT_EQ(html.find("FEASIBLE:"), std::string::npos);
}

TEST(Faults, SigtermEndsTheRunLikeSigint) {
  Background run("sigterm", "--no-report");
  ASSERT_TRUE(run.wait_frames(2)) << read_text(run.log);
  ::kill(run.pid, SIGTERM);
  const int rc = run.wait();
  ASSERT_EQ(rc, 130) << read_text(run.log);
  EXPECT_NE(read_text(run.log).find("interrupted: SIGTERM"), std::string::npos);
  EXPECT_EQ(lamiflow::reports::ResultsReader((run.dir / "results.h5").string()).status(), "interrupted");
}

TEST(Faults, KilledRunSaysRunningAndItsReportIsNotDetermined) {
  Background run("sigkill", "--no-report");
  ASSERT_TRUE(run.wait_frames(3)) << read_text(run.log);
  ::kill(run.pid, SIGKILL);
  EXPECT_EQ(run.wait(), 128 + SIGKILL);
  {
    lamiflow::reports::ResultsReader r((run.dir / "results.h5").string());
    EXPECT_EQ(r.status(), "running");
    EXPECT_GE(r.frame_count(), 3);
  }
  const Cmd c = run_cli("report " + run.dir.string() + " --no-images --no-vtk");
  ASSERT_EQ(c.rc, 0) << c.out;
  EXPECT_NE(c.out.find("not determined"), std::string::npos) << c.out;
  const std::string html = read_text(run.dir / "report" / "index.html");
  EXPECT_NE(html.find("NOT DETERMINED: the run is incomplete"), std::string::npos);
  EXPECT_NE(html.find("still says &quot;running&quot;"), std::string::npos);
  EXPECT_EQ(html.find("FEASIBLE:"), std::string::npos);
  EXPECT_EQ(html.find("the solver reached the end of the schedule"), std::string::npos);
}

TEST(Faults, SummaryOrResolvedCaseThatCannotBeWrittenFailsTheRun) {
  // A folder in the place of the file: the rename of the finished temporary file fails.
  const fs::path d = fresh_dir("summary_dir");
  fs::create_directories(d / "summary.json" / "x");
  const Cmd c = run_cli("run " + scene("single_element.toml") + " -o " + d.string() + " -q --no-report");
  EXPECT_EQ(c.rc, 4) << c.out;
  EXPECT_NE(c.out.find("summary.json"), std::string::npos) << c.out;
  EXPECT_FALSE(fs::exists(d / "summary.json.tmp"));
  EXPECT_EQ(lamiflow::reports::ResultsReader((d / "results.h5").string()).status(), "completed");

  const fs::path d2 = fresh_dir("resolved_dir");
  fs::create_directories(d2 / "resolved.toml" / "x");
  const Cmd c2 = run_cli("run " + scene("single_element.toml") + " -o " + d2.string() + " -q --no-report");
  EXPECT_EQ(c2.rc, 4) << c2.out;
  EXPECT_NE(c2.out.find("resolved.toml"), std::string::npos) << c2.out;
  EXPECT_FALSE(fs::exists(d2 / "results.h5"));  // nothing run
}
