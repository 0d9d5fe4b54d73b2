/// Case files: every kind of bad input gets an error naming file, line, key, value and range;
/// --set reaches every key; the resolved case reads back to the same case.
#include <gtest/gtest.h>

#include <string>

#include "app/case_file.hpp"
#include "core/case.hpp"
#include "core/simulation.hpp"

namespace lamiflow::app {
namespace {

const char* MINIMAL = R"(
[mesh]
type = "block"
[materials.lft]
type = "suspension"
[time]
end_time = 0.1
)";

std::string error_of(const std::string& text, const std::vector<std::string>& sets = {}) {
  try {
    Case c = parse_case(text, "case.toml", sets);
    (void)build_model(c);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

void expect_contains(const std::string& msg, const std::vector<std::string>& parts) {
  ASSERT_FALSE(msg.empty()) << "expected an error";
  for (const auto& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << "'" << p << "' not in: " << msg;
}

TEST(CaseFile, MinimalCaseGetsDefaults) {
  const Case c = parse_case(MINIMAL, "case.toml");
  EXPECT_EQ(c.materials.at("lft").eta_E, 4.7);
  EXPECT_EQ(c.time.safety, 0.9);
  EXPECT_NO_THROW(build_model(c));
}

TEST(CaseFile, MalformedTomlNamesFileAndLine) {
  expect_contains(error_of("[mesh\ntype = 1\n"), {"case.toml:1", "malformed TOML"});
}

TEST(CaseFile, UnknownKeyNamesKeyAndLine) {
  expect_contains(error_of(std::string(MINIMAL) + "[output]\nframez = 3\n"), {"case.toml:9", "unknown key output.framez", "frames"});
}

TEST(CaseFile, OutOfRangeValueNamesKeyValueAndRange) {
  std::string t = MINIMAL;
  t.replace(t.find("type = \"suspension\""), 19, "type = \"suspension\"\neta_E = -1.0");
  expect_contains(error_of(t), {"case.toml:6", "materials.lft.eta_E = -1", "MPa*s", "(0, inf)"});
}

TEST(CaseFile, WrongTypeAndBadChoice) {
  expect_contains(error_of(std::string(MINIMAL) + "[output]\nframes = \"ten\"\n"), {"output.frames", "integer"});
  std::string t = MINIMAL;
  t.replace(t.find("type = \"block\""), 14, "type = \"sphere\"");
  expect_contains(error_of(t), {"mesh.type = \"sphere\"", "\"block\", \"cylinder\""});
}

TEST(CaseFile, MissingRequiredKey) {
  expect_contains(error_of(std::string(MINIMAL) + "[[bc]]\ncomponents = [\"x\"]\n"), {"bc[0].nodes", "required"});
  // end_time may be left out only when a press ends the run.
  expect_contains(error_of("[materials.lft]\ntype = \"suspension\"\n[time]\nsafety = 0.5\n"), {"time.end_time = 0"});
}

TEST(CaseFile, OrientationIntervalIsAnIntegerOfAtLeastOne) {
  EXPECT_EQ(build_model(parse_case(MINIMAL, "case.toml")).time.orientation_interval, 1);
  EXPECT_EQ(build_model(parse_case(MINIMAL, "case.toml", {"time.orientation_interval=10"})).time.orientation_interval, 10);
  expect_contains(error_of(std::string(MINIMAL) + "orientation_interval = 0\n"),
                  {"case.toml:8", "time.orientation_interval = 0", "[1, 1e+09]"});
  expect_contains(error_of(MINIMAL, {"time.orientation_interval=2.5"}), {"time.orientation_interval", "integer"});
  expect_contains(error_of(MINIMAL, {"time.orientation_interval=-3"}), {"time.orientation_interval = -3"});
}

TEST(CaseFile, OrientationModelKeysReachTheModelWithTheirPublishedDefaults) {
  const auto law = [](const std::vector<std::string>& sets) {
    return std::get<SuspensionParams>(build_model(parse_case(MINIMAL, "case.toml", sets)).materials.at(0).law).orientation;
  };
  const auto iard = law({"materials.lft.model=iard"});
  EXPECT_EQ(iard.model, orientation::Model::iard);
  EXPECT_EQ(iard.C_I, 0.0562);  // iard_C_I's default, not C_I's 0
  EXPECT_EQ(iard.C_M, 0.9977);
  const auto mrd = law({"materials.lft.model=mrd"});
  EXPECT_EQ(mrd.C_I, 0.0198);
  EXPECT_EQ(mrd.mrd_D[2], 0.15);
  const auto ard = law({"materials.lft.model=ard-rsc", "materials.lft.rsc_kappa=0.0333"});
  EXPECT_EQ(ard.ard_b[0], 1.924e-4);
  EXPECT_EQ(ard.kappa_rsc, 0.0333);
  const auto pr = law({"materials.lft.model=pard-rpr", "materials.lft.pard_C_I=0.02", "materials.lft.pard_omega=0.9",
                       "materials.lft.rpr_alpha=0.5", "materials.lft.closure=exact"});
  EXPECT_EQ(pr.model, orientation::Model::pard_rpr);
  EXPECT_EQ(pr.closure, orientation::Closure::exact);
  EXPECT_EQ(pr.C_I, 0.02);
  EXPECT_EQ(pr.omega, 0.9);
  EXPECT_EQ(pr.rpr_alpha, 0.5);
  EXPECT_EQ(law({"materials.lft.model=folgar-tucker", "materials.lft.C_I=0.01"}).C_I, 0.01);
  expect_contains(error_of(MINIMAL, {"materials.lft.pard_omega=0.3"}), {"materials.lft.pard_omega = 0.3", "[0.5, 1]"});
  expect_contains(error_of(MINIMAL, {"materials.lft.rpr_alpha=1.0"}), {"materials.lft.rpr_alpha = 1", "[0, 1)"});
  expect_contains(error_of(MINIMAL, {"materials.lft.mrd_D=[1.0, 0.8]"}), {"materials.lft.mrd_D", "exactly 3"});
  expect_contains(error_of(MINIMAL, {"materials.lft.model=ard"}), {"materials.lft.model", "iard-rpr"});
}

TEST(CaseFile, InvalidOrientationTensor) {
  expect_contains(error_of(MINIMAL, {"materials.lft.A0=[0.6, 0.6, 0.0, 0.0, 0.0, 0.0]"}), {"A0", "trace 1"});
  expect_contains(error_of(MINIMAL, {"materials.lft.A0=[0.6, 0.6, -0.2, 0.0, 0.0, 0.0]"}), {"A0", "negative eigenvalue"});
}

TEST(CaseFile, InconsistentMaterialsAndLayers) {
  expect_contains(error_of(std::string(MINIMAL) + "[[layers]]\nmaterial = \"wft\"\nthickness = 1.0\n"),
                  {"layers[0].material = \"wft\""});
  expect_contains(error_of(MINIMAL, {"materials.lft.type=\"orthotropic\"", "materials.lft.nu12=1.5"}), {"nu12 = 1.5", "sqrt(E1/E2)"});
  // A suspension key on an orthotropic material is unknown there.
  expect_contains(error_of(MINIMAL, {"materials.lft.type=\"orthotropic\"", "materials.lft.eta_E=3"}), {"unknown key materials.lft.eta_E"});
}

TEST(CaseFile, BendingRatioNeedsOneElementThroughTheLayerAndARatioInItsRange) {
  const std::vector<std::string> woven = {"materials.lft.type=\"orthotropic\"", "materials.lft.bending_ratio=0.1"};
  auto two = woven;
  two.push_back("mesh.block.divisions=[2, 2, 2]");
  expect_contains(error_of(MINIMAL, two), {"layers[0].divisions = 2", "bending_ratio = 0.1", "75 %", "layers[0].divisions = 1"});
  auto one = woven;
  one.push_back("mesh.block.divisions=[2, 2, 1]");
  EXPECT_EQ(error_of(MINIMAL, one), "");
  EXPECT_EQ(std::get<OrthotropicParams>(build_model(parse_case(MINIMAL, "case.toml", one)).materials.at(0).law).bending_ratio, 0.1);
  expect_contains(error_of(MINIMAL, {"materials.lft.type=\"orthotropic\"", "materials.lft.bending_ratio=0", "mesh.block.divisions=[2, 2, 1]"}),
                  {"bending_ratio", "0"});
  expect_contains(error_of(MINIMAL, {"materials.lft.type=\"orthotropic\"", "materials.lft.bending_ratio=1.5", "mesh.block.divisions=[2, 2, 1]"}),
                  {"bending_ratio", "1.5"});
}

// [structure.load] is checked with the case, before the run it follows: supports without a
// load, a load without supports, a set name outside the six (the key's own choices).
TEST(CaseFile, StructuralLoadCaseNeedsSupportsAndALoad) {
  expect_contains(error_of(MINIMAL, {"structure.load.clamp=[\"xmin\"]"}), {"structure.load.force = [0, 0, 0]", "no load"});
  expect_contains(error_of(MINIMAL, {"structure.load.pressure=0.01"}), {"structure.load.clamp", "supports"});
  expect_contains(error_of(MINIMAL, {"structure.load.clamp=[\"top\"]", "structure.load.pressure=0.01"}), {"structure.load.clamp", "top"});
  EXPECT_EQ(error_of(MINIMAL, {"structure.load.symmetry=[\"xmin\", \"ymin\"]", "structure.load.clamp=[\"xmax\"]",
                               "structure.load.pressure=0.01"}),
            "");
  EXPECT_EQ(error_of(MINIMAL), "");  // no load case at all
}

TEST(CaseFile, SetReachesNestedAndArrayKeys) {
  const std::string t = std::string(MINIMAL) + "[[bc]]\nnodes = \"ymin\"\ncomponents = [\"y\"]\n";
  const Case c = parse_case(t, "case.toml", {"materials.lft.eta_E=9.5", "bc[0].type=velocity", "bc[0].velocity=-0.25",
                                            "mesh.block.divisions=[2, 3, 4]", "case.title=my run"});
  EXPECT_EQ(c.materials.at("lft").eta_E, 9.5);
  EXPECT_EQ(c.bcs[0].type, "velocity");
  EXPECT_EQ(c.bcs[0].velocity, -0.25);
  EXPECT_EQ(c.mesh.block.divisions[2], 4);
  EXPECT_EQ(c.info.title, "my run");
  expect_contains(error_of(t, {"bc[3].velocity=1"}), {"bc has no entry [3]"});
  expect_contains(error_of(MINIMAL, {"time.safty=0.5"}), {"from --set", "unknown key time.safty"});
  expect_contains(error_of(MINIMAL, {"novalue"}), {"key.path=value"});
}

TEST(CaseFile, ResolvedCaseRoundTrips) {
  const Case c = parse_case(std::string(MINIMAL) + "[[bc]]\nnodes = \"ymin\"\ncomponents = [\"y\"]\nhistory = [[0.0, 0.0], [1.0, 2.0]]\n",
                            "case.toml");
  const std::string r1 = resolved_toml(c);
  const Case c2 = parse_case(r1, "resolved.toml");
  EXPECT_EQ(resolved_toml(c2), r1);
  EXPECT_NE(r1.find("eta_S = 0.094"), std::string::npos);
}

TEST(CaseFile, ReferenceListsEveryKey) {
  const std::string ref = case_reference();
  for (const char* k : {"eta_E", "kappa_mode", "closure", "E3", "nu23", "target_dt", "history", "press", "frames", "stack_axis"})
    EXPECT_NE(ref.find(std::string("`") + k + "`"), std::string::npos) << k;
}

TEST(CaseFile, InvertedReferenceElementIsRejected) {
  ModelSpec s;
  s.mesh = make_block({0, 0, 0}, {1, 1, 1}, {1, 1, 1}, 2, {});
  std::swap(s.mesh.hex[1], s.mesh.hex[3]);  // mirror the bottom face: negative Jacobian
  std::swap(s.mesh.hex[5], s.mesh.hex[7]);
  s.materials.push_back({"lft", SuspensionParams{}});
  s.element_material.assign(1, 0);
  try {
    Simulation sim(std::move(s));
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    expect_contains(e.what(), {"element 0", "non-positive reference Jacobian"});
  }
}

TEST(CaseFile, InfiniteAndNanNumbersAreRejectedWithFileKeyValueAndRange) {
  // TOML's inf and nan parse as numbers; no key takes them (issue 17: they passed `check` and
  // failed later as instabilities or a -nan Jacobian).
  const std::string block = "[mesh]\ntype = \"block\"\n[mesh.block]\nsize = [1.0, 1.0, 1.0]\n[materials.lft]\ntype = \"suspension\"\n[time]\nend_time = 0.1\n";
  expect_contains(error_of(block, {"time.end_time=inf"}), {"case.toml (from --set)", "time.end_time = inf", "[0, inf)"});
  expect_contains(error_of(block, {"time.dt=inf"}), {"time.dt = inf", "[0, inf)"});
  expect_contains(error_of(block, {"time.end_time=nan"}), {"time.end_time = nan"});
  expect_contains(error_of(block, {"press.speed=inf"}), {"press.speed = inf", "(0, inf)"});
  expect_contains(error_of(block, {"mesh.block.size=[1.0, inf, 1.0]"}), {"mesh.block.size = inf", "(0, inf)"});
  expect_contains(error_of(block, {"mesh.block.origin=[-inf, 0.0, 0.0]"}), {"mesh.block.origin = -inf", "any finite number"});
  expect_contains(error_of(block, {"mesh.type=cylinder", "mesh.cylinder.radius=inf"}), {"mesh.cylinder.radius = inf"});
  expect_contains(error_of(block, {"layers=[{material = \"lft\", thickness = inf}]"}), {"layers[0].thickness = inf"});
  // In a file: the line too; and in rows of numbers (a press schedule).
  expect_contains(error_of(block + "[press]\nschedule = [[0.0, 1.0], [inf, 2.0]]\n"), {"case.toml:10", "press.schedule = inf"});
}

TEST(CaseFile, SetIndicesMustBeWholeNumbersWithinTheArray) {
  const std::string c = std::string(MINIMAL) + "[[bc]]\ntype = \"fixed\"\nnodes = \"zmin\"\ncomponents = [\"z\"]\n";
  expect_contains(error_of(c, {"bc[x].velocity=-1"}), {"--set bc[x].velocity", "the index of bc[x] must be a whole number"});
  expect_contains(error_of(c, {"bc[-1].velocity=-1"}), {"the index of bc[-1] must be a whole number"});
  expect_contains(error_of(c, {"bc[].velocity=-1"}), {"the index of bc[] must be a whole number"});
  expect_contains(error_of(c, {"bc[99999999999999999999].velocity=-1"}), {"must be a whole number"});
  expect_contains(error_of(c, {"bc[3].velocity=-1"}), {"bc has no entry [3]", "it has 1: [0] to [0]"});
  const std::string msg = error_of(c, {"bc[-1].velocity=-1"});
  EXPECT_EQ(msg.find("18446744073709551615"), std::string::npos) << msg;
  EXPECT_EQ(msg.find("stoul"), std::string::npos) << msg;
}

}  // namespace
}  // namespace lamiflow::app
