/// Rigid tools: signed distances of analytic and meshed tools, STL reading, surface checks
/// (flipped triangles, holes), a charge that starts inside a tool, and a meshed platen that
/// gives the rheometer force of the analytic one.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "core/contact/rigid_tool.hpp"
#include "tests/support/run_case.hpp"

namespace lamiflow {
namespace {

/// A square plate [-a, a]^2 at z = z0 with n x n quads split in two triangles, normal -z
/// (an upper platen facing down) or +z.
TriangleSurface plate(double a, double z0, int n, bool facing_down) {
  TriangleSurface s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) s.vertices.push_back({-a + 2 * a * i / n, -a + 2 * a * j / n, z0});
  const auto id = [&](int i, int j) { return static_cast<std::int32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      std::array<std::int32_t, 3> t1{id(i, j), id(i + 1, j), id(i + 1, j + 1)}, t2{id(i, j), id(i + 1, j + 1), id(i, j + 1)};
      if (facing_down) {
        std::swap(t1[1], t1[2]);
        std::swap(t2[1], t2[2]);
      }
      s.triangles.push_back(t1);
      s.triangles.push_back(t2);
    }
  return s;
}

TEST(RigidTool, PlaneAndDiskSignedDistance) {
  ToolSpec p;
  p.name = "p";
  p.point = {0, 0, 1};
  p.normal = {0, 0, -2};  // normalised by the tool
  ToolGeometry g(p, 1.0);
  double n[3];
  const double q[3] = {3, 4, 0.25};
  EXPECT_NEAR(g.signed_distance(q, n), 0.75, 1e-15);
  EXPECT_NEAR(n[2], -1.0, 1e-15);
  p.shape = ToolShape::disk;
  p.radius = 2.0;
  ToolGeometry d(p, 1.0);
  EXPECT_TRUE(std::isinf(d.signed_distance(q, n)));  // beyond the rim: no contact possible
  const double q2[3] = {1, 1, 1.5};
  EXPECT_NEAR(d.signed_distance(q2, n), -0.5, 1e-15);
}

TEST(RigidTool, MeshedPlateMatchesThePlaneWithinTheBand) {
  ToolSpec t;
  t.name = "upper";
  t.shape = ToolShape::mesh;
  t.surface = plate(10.0, 2.0, 8, true);
  ToolGeometry g(t, 1.0);
  double n[3];
  for (double z : {1.2, 1.9, 2.0, 2.3}) {
    const double q[3] = {0.37, -4.1, z};
    const double d = g.signed_distance(q, n);
    EXPECT_NEAR(d, 2.0 - z, 1e-12) << z;
    EXPECT_NEAR(n[2], -1.0, 1e-12);
  }
  const double far[3] = {0, 0, -5.0};
  EXPECT_TRUE(std::isinf(g.signed_distance(far, n)));  // outside the search band
}

TEST(RigidTool, SurfaceChecksNamePlaces) {
  TriangleSurface s = plate(1.0, 0.0, 4, false);
  EXPECT_NO_THROW(validate_surface("lower", s));
  TriangleSurface flipped = s;
  std::swap(flipped.triangles[5][1], flipped.triangles[5][2]);
  try {
    validate_surface("lower", flipped);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("inconsistent normals"), std::string::npos) << e.what();
  }
  TriangleSurface holed = s;
  holed.triangles.erase(holed.triangles.begin() + 12, holed.triangles.begin() + 14);  // an inner quad
  try {
    validate_surface("lower", holed);
    ADD_FAILURE();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("hole"), std::string::npos) << e.what();
  }
}

TEST(RigidTool, StlAsciiAndBinaryReadTheSame) {
  const TriangleSurface s = plate(1.0, 0.5, 2, false);
  const auto dir = std::filesystem::temp_directory_path();
  {
    std::ofstream a(dir / "lamiflow_plate.stl");
    a << "solid plate\n";
    for (const auto& t : s.triangles) {
      a << "facet normal 0 0 1\nouter loop\n";
      for (int k = 0; k < 3; ++k) a << "vertex " << s.vertices[t[k]][0] << " " << s.vertices[t[k]][1] << " " << s.vertices[t[k]][2] << "\n";
      a << "endloop\nendfacet\n";
    }
    a << "endsolid plate\n";
    std::ofstream b(dir / "lamiflow_plate_bin.stl", std::ios::binary);
    char header[80] = {};
    b.write(header, 80);
    const std::uint32_t n = static_cast<std::uint32_t>(s.triangles.size());
    b.write(reinterpret_cast<const char*>(&n), 4);
    for (const auto& t : s.triangles) {
      float f[12] = {0, 0, 1};
      for (int k = 0; k < 3; ++k)
        for (int d = 0; d < 3; ++d) f[3 + 3 * k + d] = static_cast<float>(s.vertices[t[k]][d]);
      b.write(reinterpret_cast<const char*>(f), 48);
      const std::uint16_t attr = 0;
      b.write(reinterpret_cast<const char*>(&attr), 2);
    }
  }
  const TriangleSurface a = read_stl((dir / "lamiflow_plate.stl").string());
  const TriangleSurface b = read_stl((dir / "lamiflow_plate_bin.stl").string());
  EXPECT_EQ(a.triangles.size(), s.triangles.size());
  EXPECT_EQ(a.vertices.size(), s.vertices.size());  // shared vertices merged
  EXPECT_EQ(b.triangles.size(), s.triangles.size());
  EXPECT_EQ(b.vertices.size(), s.vertices.size());
  EXPECT_THROW(read_stl((dir / "does_not_exist.stl").string()), std::invalid_argument);
}

TEST(RigidTool, ChargeStartingInsideAToolIsAnError) {
  try {
    test::run_scene("rheometer.toml", {"tools[1].point=[0.0, 0.0, 9.0]"});
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("inside tool 'upper_platen'"), std::string::npos) << m;
    EXPECT_NE(m.find("0.5 mm"), std::string::npos) << m;
  }
}

TEST(RigidTool, MeshedUpperPlatenGivesTheAnalyticForce) {
  // The rheometer's upper platen as an STL plate: the same press force as the analytic plane.
  const TriangleSurface s = plate(80.0, 9.5, 16, true);
  const auto path = std::filesystem::temp_directory_path() / "lamiflow_upper_platen.stl";
  {
    std::ofstream a(path);
    a.precision(17);
    a << "solid p\n";
    for (const auto& t : s.triangles) {
      a << "facet normal 0 0 -1\nouter loop\n";
      for (int k = 0; k < 3; ++k) a << "vertex " << s.vertices[t[k]][0] << " " << s.vertices[t[k]][1] << " " << s.vertices[t[k]][2] << "\n";
      a << "endloop\nendfacet\n";
    }
    a << "endsolid p\n";
  }
  const std::vector<std::string> coarse = {"layers[0].divisions=2", "mesh.cylinder.core_divisions=2",
                                           "mesh.cylinder.ring_divisions=2", "press.final_gap=8.5"};
  auto ref = test::run_scene("rheometer.toml", coarse);
  std::vector<std::string> meshed = coarse;
  for (const char* k : {"tools[1].shape=\"mesh\"", "press.initial_gap=9.5"}) meshed.push_back(k);
  meshed.push_back("tools[1].file=\"" + path.string() + "\"");
  auto mes = test::run_scene("rheometer.toml", meshed);
  const double f_ref = ref->sim->history().at("press_force").back();
  const double f_mesh = mes->sim->history().at("press_force").back();
  EXPECT_NEAR(f_mesh / f_ref, 1.0, 1e-6);
}

}  // namespace
}  // namespace lamiflow
