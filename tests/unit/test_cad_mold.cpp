/// Molds from a user's CAD: STEP surfaces triangulated with gmsh, sewn, oriented towards the
/// charge, used as rigid mesh tools (geometry issue: "STEP or IGES surfaces"). IGES goes
/// through the same OpenCASCADE import, but Debian's gmsh 4.8 cannot write IGES, so no IGES
/// input is made here (README "Known limitations").
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmsh.h>

#include "app/case_file.hpp"
#include "app/model_builder.hpp"
#include "core/simulation.hpp"
#include "geometry/cad_mold.hpp"

namespace lamiflow {
namespace {

namespace fs = std::filesystem;

/// A V-shaped groove of two planar faces sharing the edge y = 0 (z = 0 there, rising to
/// z = 50 slope at |y| = 50), 200 mm along x, written as STEP with gmsh's OCC kernel.
fs::path write_groove(const std::string& name, double slope) {
  const fs::path p = fs::temp_directory_path() / name;
  gmsh::initialize(0, nullptr, false);
  gmsh::option::setNumber("General.Terminal", 0);
  gmsh::model::add("groove");
  namespace occ = gmsh::model::occ;
  const double h = 50.0 * slope;
  const int a = occ::addPoint(-100, -50, h), b = occ::addPoint(100, -50, h), c = occ::addPoint(100, 0, 0),
            d = occ::addPoint(-100, 0, 0), e = occ::addPoint(100, 50, h), f = occ::addPoint(-100, 50, h);
  const int l1 = occ::addLine(a, b), l2 = occ::addLine(b, c), l3 = occ::addLine(c, d), l4 = occ::addLine(d, a);
  const int l5 = occ::addLine(c, e), l6 = occ::addLine(e, f), l7 = occ::addLine(f, d);
  occ::addPlaneSurface({occ::addCurveLoop({l1, l2, l3, l4})});
  occ::addPlaneSurface({occ::addCurveLoop({-l3, l5, l6, l7})});
  occ::synchronize();
  gmsh::write(p.string());
  gmsh::finalize();
  return p;
}

TEST(CadMold, StepGrooveIsSewnOrientedAndGivesExactDistances) {
  EXPECT_TRUE(geometry::is_cad_file("a/b/MOLD.STP") && geometry::is_cad_file("m.iges") && geometry::is_cad_file("m.IGS"));
  EXPECT_FALSE(geometry::is_cad_file("mold.stl") || geometry::is_cad_file("step"));
  for (const char* name : {"lamiflow_groove.step", "lamiflow_groove.stp"}) {
    const fs::path file = write_groove(name, 0.2);
    ASSERT_TRUE(geometry::is_cad_file(file.string()));
    const TriangleSurface s = geometry::read_cad_surface(file.string(), 10.0, {0.0, 0.0, 1.0});
    ASSERT_GT(s.triangles.size(), 100u) << name;
    // Sewn along the shared edge (no hole there) and consistently oriented: validate_surface
    // throws on a hole inside the surface or on flipped neighbours.
    EXPECT_NO_THROW(validate_surface(name, s)) << name;
    ToolSpec t;
    t.name = name;
    t.shape = ToolShape::mesh;
    t.surface = s;
    const ToolGeometry g(t, 20.0);
    // Above the groove: the distance to the planes z = 0.2 |y| (normal towards +z, positive
    // on the working side); the triangulation of planar faces is exact up to round-off.
    for (const double y : {-30.0, -10.0, 15.0, 35.0}) {
      const double p[3] = {20.0, y, 0.2 * std::abs(y) + 3.0};
      double n[3];
      const double d = g.signed_distance(p, n);
      EXPECT_NEAR(d, 3.0 / std::sqrt(1.0 + 0.04), 1e-9) << name << " y = " << y;
      EXPECT_GT(n[2], 0.9);
    }
    // Asked for the other side, every triangle flips.
    const TriangleSurface r = geometry::read_cad_surface(file.string(), 10.0, {0.0, 0.0, -1.0});
    ToolSpec tr = t;
    tr.surface = r;
    const ToolGeometry gr(tr, 20.0);
    const double p[3] = {0.0, 20.0, 2.0};
    double n[3];
    EXPECT_NEAR(gr.signed_distance(p, n), -g.signed_distance(p, n), 1e-9);
    fs::remove(file);
  }
}

TEST(CadMold, CaseToolFromStepPressesTheBlockLikeAPlane) {
  // A case whose lower tool is a STEP groove with slope 0 (a flat face at z = 0) gives the same
  // model as the analytic plane: the node on it is in contact, one above it is not.
  const fs::path file = write_groove("lamiflow_flat.step", 0.0);
  const fs::path dir = fs::temp_directory_path() / "lamiflow_cad_case";
  fs::create_directories(dir);
  fs::copy_file(file, dir / "flat.step", fs::copy_options::overwrite_existing);
  std::ofstream(dir / "case.toml") << R"(
[mesh]
type = "block"
[mesh.block]
origin = [-10.0, -10.0, 0.0]
size = [20.0, 20.0, 2.0]
divisions = [2, 2, 1]
[materials.m]
type = "suspension"
[[tools]]
name = "bottom"
shape = "mesh"
file = "flat.step"
normal = [0.0, 0.0, 1.0]
mesh_size = 25.0
[[tools]]
name = "top"
shape = "plane"
point = [0.0, 0.0, 2.0]
normal = [0.0, 0.0, -1.0]
motion = "press"
[press]
initial_gap = 2.0
final_gap = 1.9
speed = 1.0
[time]
mass_scaling = "fixed"
target_dt = 1e-4
[output]
progress_seconds = 0
write_frames = false
)";
  const ModelSpec m = app::make_model(app::read_case((dir / "case.toml").string(), {}));
  ASSERT_EQ(m.tools.size(), 2u);
  EXPECT_EQ(m.tools[0].name, "bottom");
  Simulation sim(m);
  sim.run(nullptr);
  const auto& h = sim.history();
  EXPECT_NEAR(h.at("gap").back(), 1.9, 1e-9);
  // The press force is carried by the STEP mold: its reaction balances the press.
  EXPECT_GT(h.at("tool_force_bottom").back(), 0.0);
  EXPECT_NEAR(h.at("tool_force_bottom").back() / h.at("tool_force_top").back(), 1.0, 0.05);
  for (std::size_t i = 0; i < sim.n_nodes(); ++i) EXPECT_GT(sim.z()[i], -1e-9);
  // Unreadable CAD: the error names the tool, the key and the file.
  std::ofstream(dir / "bad.step") << "not a STEP file\n";
  std::string what;
  try {
    app::make_model(app::read_case((dir / "case.toml").string(), {"tools[0].file=\"bad.step\""}));
  } catch (const std::invalid_argument& e) {
    what = e.what();
  }
  EXPECT_NE(what.find("tools[0] ('bottom').file"), std::string::npos) << what;
  EXPECT_NE(what.find("bad.step"), std::string::npos) << what;
  fs::remove_all(dir);
  fs::remove(file);
}

}  // namespace
}  // namespace lamiflow
