/// Study plans (optimize/study/study.hpp): bad input names the plan file, line, key, value and the
/// admissible range; DOE points and --set values.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "app/case_file.hpp"
#include "optimize/study/study.hpp"

using namespace lamiflow::study;
using lamiflow::app::read_case;
namespace fs = std::filesystem;

namespace {

const std::string CASE = std::string(LAMIFLOW_SOURCE_DIR) + "/templates/studies/flat_fill_case.toml";

std::string write_plan(const std::string& name, const std::string& text) {
  const fs::path dir = fs::temp_directory_path() / ("lamiflow_plan_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  std::ofstream(p) << "[study]\ncase = \"" << CASE << "\"\n" << text;
  return p.string();
}

const char* OPT_TAIL = R"(
[objective]
metric = "charge_area"
[[constraints]]
metric = "fill"
min = 0.99
)";

/// The PlanError message of reading `text` as a plan of `kind`.
std::string plan_error(const std::string& name, const std::string& text, const std::string& kind) {
  const std::string path = write_plan(name, text);
  try {
    (void)read_plan(path, kind, read_case);
  } catch (const PlanError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no PlanError for " << name;
  return "";
}

}  // namespace

TEST(StudyPlan, AFactorKeyTheCaseDoesNotHaveIsNamed) {
  const std::string m = plan_error("bad_key.toml", R"(
[[factors]]
key = "charges[0].lenght"
levels = [60.0, 70.0]
)", "doe");
  EXPECT_NE(m.find("bad_key.toml:5:"), std::string::npos) << m;  // file and line of the key
  EXPECT_NE(m.find("factors[0].key"), std::string::npos) << m;
  EXPECT_NE(m.find("charges[0].lenght"), std::string::npos) << m;
  EXPECT_NE(m.find("unknown key"), std::string::npos) << m;   // the case reader's reason, with the known keys
  EXPECT_NE(m.find("length"), std::string::npos) << m;
  const std::string m2 = plan_error("bad_index.toml", R"(
[[factors]]
key = "charges[3].length"
levels = [60.0]
)", "doe");
  EXPECT_NE(m2.find("has no entry [3]"), std::string::npos) << m2;
}

TEST(StudyPlan, EmptyBoundsAndOutOfRangeValuesAreErrors) {
  const std::string m = plan_error("empty.toml", std::string(R"(
[[variables]]
key = "charges[0].length"
lower = 80.0
upper = 80.0
)") + OPT_TAIL, "optimize");
  EXPECT_NE(m.find("empty.toml:"), std::string::npos) << m;
  EXPECT_NE(m.find("variables[0].lower"), std::string::npos) << m;
  EXPECT_NE(m.find("empty bounds"), std::string::npos) << m;
  EXPECT_NE(m.find("lower < upper"), std::string::npos) << m;
  // A bound outside the case key's admissible range: the case's range is quoted.
  const std::string r = plan_error("range.toml", std::string(R"(
[[variables]]
key = "press.final_gap"
lower = -1.0
upper = 3.0
)") + OPT_TAIL, "optimize");
  EXPECT_NE(r.find("variables[0].key"), std::string::npos) << r;
  EXPECT_NE(r.find("press.final_gap = -1"), std::string::npos) << r;
  EXPECT_NE(r.find("range"), std::string::npos) << r;
}

TEST(StudyPlan, UnknownMetricAlgorithmDesignAndKeysAreErrors) {
  const std::string var = R"(
[[variables]]
key = "charges[0].length"
lower = 60.0
upper = 80.0
)";
  const std::string metric = plan_error("metric.toml", var + "[objective]\nmetric = \"fil\"\n", "optimize");
  EXPECT_NE(metric.find("objective.metric"), std::string::npos) << metric;
  EXPECT_NE(metric.find("\"fil\" is not a metric: one of"), std::string::npos) << metric;
  EXPECT_NE(metric.find("max_press_force"), std::string::npos) << metric;
  const std::string algo = plan_error("algo.toml", var + OPT_TAIL + "[optimizer]\nalgorithm = \"simplex\"\n", "optimize");
  EXPECT_NE(algo.find("algo.toml:"), std::string::npos) << algo;
  EXPECT_NE(algo.find("optimizer.algorithm"), std::string::npos) << algo;
  EXPECT_NE(algo.find("\"simplex\" is not admissible: one of \"cobyla\""), std::string::npos) << algo;
  const std::string native = plan_error("native.toml", var + OPT_TAIL + "[optimizer]\nalgorithm = \"bobyqa\"\nconstraints = \"native\"\n", "optimize");
  EXPECT_NE(native.find("no native constraints"), std::string::npos) << native;
  const std::string design = plan_error("design.toml", "[[factors]]\nkey = \"charges[0].length\"\nlower = 60.0\nupper = 80.0\n[design]\ntype = \"lhs\"\n", "doe");
  EXPECT_NE(design.find("design.points"), std::string::npos) << design;
  const std::string unknown = plan_error("unknown.toml", var + OPT_TAIL + "[optimizer]\nmax_evals = 3\n", "optimize");
  EXPECT_NE(unknown.find("optimizer.max_evals: unknown key"), std::string::npos) << unknown;
  const std::string section = plan_error("section.toml", var + OPT_TAIL + "[design]\ntype = \"lhs\"\n", "optimize");
  EXPECT_NE(section.find("unknown section"), std::string::npos) << section;
  const std::string region = plan_error("region.toml", var + OPT_TAIL + "[[metrics.regions]]\nname = \"a\"\nbox = [1.0, 0.0, 0.0, 1.0]\n", "optimize");
  EXPECT_NE(region.find("metrics.regions[0].box"), std::string::npos) << region;
}

TEST(StudyPlan, DoePointsCoverTheDesign) {
  const std::string path = write_plan("doe.toml", R"(
[[factors]]
key = "charges[0].length"
lower = 60.0
upper = 80.0
count = 3
linked = ["charges[0].width"]
linked_factors = [0.5]
[[factors]]
key = "mesh.charge.symmetry"
levels = ["quarter", "half"]
[metrics]
trim = [-50.0, 50.0, -30.0, 30.0]
[[metrics.regions]]
name = "centre"
box = [-10.0, 10.0, -10.0, 10.0]
)");
  const StudyPlan p = read_plan(path, "doe", read_case);
  const auto pts = doe_points(p);
  ASSERT_EQ(pts.size(), 6u);
  EXPECT_EQ(pts[0].sets, (std::vector<std::string>{"charges[0].length=60.0", "charges[0].width=30.0", "mesh.charge.symmetry=\"quarter\""}));
  EXPECT_EQ(pts[5].sets[0], "charges[0].length=80.0");
  EXPECT_EQ(pts[5].sets[2], "mesh.charge.symmetry=\"half\"");
  EXPECT_TRUE(std::isnan(pts[5].value[1]));
  EXPECT_EQ(p.thresholds.regions.size(), 1u);
  EXPECT_EQ(set_value(70.0), "70.0");
  EXPECT_EQ(set_value(0.1), "0.1");
  EXPECT_EQ(set_value(1e-5), "1e-05");
}

TEST(StudyPlan, EveryTemplatePlanReads) {
  // templates/studies/*_optimize.toml and *_doe.toml: every key valid, every varied key tried
  // on its base case at its bounds (no run).
  int n = 0;
  for (const auto& e : fs::directory_iterator(std::string(LAMIFLOW_SOURCE_DIR) + "/templates/studies")) {
    const std::string name = e.path().stem().string();
    const bool opt = name.size() > 9 && name.compare(name.size() - 9, 9, "_optimize") == 0;
    const bool doe = name.size() > 4 && name.compare(name.size() - 4, 4, "_doe") == 0;
    if (!opt && !doe) continue;
    EXPECT_NO_THROW(read_plan(e.path().string(), opt ? "optimize" : "doe", read_case)) << e.path();
    ++n;
  }
  EXPECT_GE(n, 4);
}
