/// Molds from a user's CAD: STEP surfaces triangulated with gmsh, sewn, oriented towards the
/// charge, used as rigid mesh tools (geometry issue: "STEP or IGES surfaces"). Debian's gmsh
/// 4.8 cannot write IGES, so the IGES test reads a file written out below by hand (IGES 5.3,
/// one rational B-spline surface, entity 128).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include <gmsh.h>

#include "app/case_file.hpp"
#include "geometry/model_builder.hpp"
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

/// A 20 x 20 x 2 mm block pressed 0.1 mm onto the flat CAD mold `file` (a face at z = 0): the
/// same model as the analytic plane (the mold's reaction balances the press, no node below
/// it), and an unreadable file of the same type is refused naming the tool, key and file.
void expect_flat_cad_tool_presses_like_a_plane(const fs::path& file) {
  const std::string ext = file.extension().string();
  const fs::path dir = fs::temp_directory_path() / ("lamiflow_cad_case" + ext);
  fs::create_directories(dir);
  fs::copy_file(file, dir / ("flat" + ext), fs::copy_options::overwrite_existing);
  std::ofstream(dir / "case.toml") << std::string(R"(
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
file = "flat)") + ext + R"("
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
  const ModelSpec m = geometry::make_model(app::read_case((dir / "case.toml").string(), {}));
  ASSERT_EQ(m.tools.size(), 2u);
  EXPECT_EQ(m.tools[0].name, "bottom");
  Simulation sim(m);
  sim.run(nullptr);
  const auto& h = sim.history();
  EXPECT_NEAR(h.at("gap").back(), 1.9, 1e-9);
  // The press force is carried by the CAD mold: its reaction balances the press.
  EXPECT_GT(h.at("tool_force_bottom").back(), 0.0);
  EXPECT_NEAR(h.at("tool_force_bottom").back() / h.at("tool_force_top").back(), 1.0, 0.05);
  for (std::size_t i = 0; i < sim.n_nodes(); ++i) EXPECT_GT(sim.z()[i], -1e-9);
  // Unreadable CAD: the error names the tool, the key and the file.
  std::ofstream(dir / ("bad" + ext)) << "not a CAD file\n";
  std::string what;
  try {
    geometry::make_model(app::read_case((dir / "case.toml").string(), {"tools[0].file=\"bad" + ext + "\""}));
  } catch (const std::invalid_argument& e) {
    what = e.what();
  }
  EXPECT_NE(what.find("tools[0] ('bottom').file"), std::string::npos) << what;
  EXPECT_NE(what.find("bad" + ext), std::string::npos) << what;
  fs::remove_all(dir);
  fs::remove(file);
}

TEST(CadMold, CaseToolFromStepPressesTheBlockLikeAPlane) {
  // A case whose lower tool is a STEP groove with slope 0 (a flat face at z = 0) gives the same
  // model as the analytic plane: the node on it is in contact, one above it is not.
  expect_flat_cad_tool_presses_like_a_plane(write_groove("lamiflow_flat.step", 0.0));
}

/// A flat square z = 0, |x|, |y| <= 100 mm, as IGES 5.3: one bilinear B-spline surface
/// (entity 128, degree 1 x 1, knots 0 0 1 1, unit weights), fixed 80-column records.
fs::path write_flat_iges(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / name;
  std::ofstream(p) << R"(lamiflow IGES test: one flat B-spline surface                           S      1
1H,,1H;,4HTEST,8Hflat.igs,8Hlamiflow,3H0.1,32,38,6,308,15,4HTEST,1.0,2,2G      1
HMM,1,1.0,15H20261214.120000,1.0E-6,200.0,4Hnone,4Hnone,11,0,15H20261214G      2
.120000;                                                                G      3
     128       1       0       0       0       0       0       000000000D      1
     128       0       0       2       0                               0D      2
128,1,1,1,1,0,0,1,0,0,0.,0.,1.,1.,0.,0.,1.,1.,1.,1.,1.,1.,-100.,       1P      1
-100.,0.,100.,-100.,0.,-100.,100.,0.,100.,100.,0.,0.,1.,0.,1.;         1P      2
S      1G      3D      2P      2                                        T      1
)";
  return p;
}

TEST(CadMold, CaseToolFromIgesPressesTheBlockLikeAPlane) {
  // The STEP case above with an IGES lower tool: the same OpenCASCADE path (IGESControl) reads
  // it, and the block is pressed onto it with the reaction balancing the press.
  const fs::path file = write_flat_iges("lamiflow_flat.igs");
  {
    // The surface as written: the square |x|, |y| <= 100 at z = 0, triangulated at 25 mm
    // (area 4e4 mm^2 to round-off), every normal up as asked.
    const TriangleSurface s = geometry::read_cad_surface(file.string(), 25.0, {0.0, 0.0, 1.0});
    ASSERT_GE(s.triangles.size(), 32u);
    EXPECT_NO_THROW(validate_surface("flat.igs", s));
    double lo = 0.0, hi = 0.0, zmax = 0.0, area = 0.0, nz_min = 1.0;
    for (const auto& v : s.vertices) {
      lo = std::min({lo, v[0], v[1]});
      hi = std::max({hi, v[0], v[1]});
      zmax = std::max(zmax, std::abs(v[2]));
    }
    for (const auto& t : s.triangles) {
      const auto &a = s.vertices[t[0]], &b = s.vertices[t[1]], &c = s.vertices[t[2]];
      const double nz = (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
      area += 0.5 * std::abs(nz);
      nz_min = std::min(nz_min, nz > 0.0 ? 1.0 : -1.0);
    }
    EXPECT_NEAR(lo, -100.0, 1e-6);
    EXPECT_NEAR(hi, 100.0, 1e-6);
    EXPECT_LT(zmax, 1e-9);
    EXPECT_NEAR(area, 4e4, 1e-6);
    EXPECT_EQ(nz_min, 1.0) << "a triangle faces down";
  }
  expect_flat_cad_tool_presses_like_a_plane(file);
}

}  // namespace
}  // namespace lamiflow
