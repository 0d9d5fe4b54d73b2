/// gmsh geometry: tray molds, charge meshes, symmetry, and the errors for impossible input.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

#include "app/case_file.hpp"
#include "geometry/model_builder.hpp"
#include "geometry/tray.hpp"

namespace lamiflow::geometry {
namespace {

std::string error_of(const TraySpec& t) {
  try {
    validate(t);
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

/// A meshed tool of one mold surface, for its signed distance.
ToolSpec mesh_tool(const std::string& name, const TriangleSurface& surface) {
  ToolSpec t;
  t.name = name;
  t.shape = ToolShape::mesh;
  t.surface = surface;
  return t;
}

TEST(Tray, MoldsAreOrientedWatertightHeightFieldsThicknessApart) {
  TraySpec t;
  t.mesh_size = 80.0;  // coarse: the fillets are still refined by curvature
  t.curvature_segments = 12;  // (the default 24 takes 5 times as long to mesh)
  const TrayMolds m = make_tray_molds(t);
  ASSERT_GT(m.lower.triangles.size(), 1000u);
  ASSERT_GT(m.upper.triangles.size(), 1000u);
  EXPECT_NO_THROW(validate_surface("lower", m.lower));  // consistent normals, no holes
  EXPECT_NO_THROW(validate_surface("upper", m.upper));
  double zl0 = 1e9, zl1 = -1e9, zu0 = 1e9, zu1 = -1e9;
  for (const auto& v : m.lower.vertices) zl0 = std::min(zl0, v[2]), zl1 = std::max(zl1, v[2]);
  for (const auto& v : m.upper.vertices) zu0 = std::min(zu0, v[2]), zu1 = std::max(zu1, v[2]);
  EXPECT_NEAR(zl0, 0.0, 1e-9);
  EXPECT_NEAR(zl1, t.depth - t.thickness, 1e-9);
  EXPECT_NEAR(zu0, t.thickness, 1e-9);
  EXPECT_NEAR(zu1, t.depth, 1e-9);
  // Normal distance between the molds on the bottom, on a wall and on the flange: the thickness.
  const ToolGeometry gl(mesh_tool("lower", m.lower), 30.0), gu(mesh_tool("upper", m.upper), 30.0);
  const double tn = std::tan(t.draft_angle * M_PI / 180.0);
  const double x_wall = t.length / 2 - t.flange_width - (t.depth - t.thickness - 35.0) * tn;  // outer wall at z = 35
  const double probes[3][3] = {{100.0, 50.0, 1.5}, {x_wall - 1.5, 0.0, 35.0}, {t.length / 2 - 40.0, 0.0, t.depth - 1.5}};
  for (const auto& p : probes) {
    double n[3];
    const double dl = gl.signed_distance(p, n), du = gu.signed_distance(p, n);
    EXPECT_NEAR(dl + du, t.thickness, 0.05) << p[0] << " " << p[2];  // chordal error of the wall triangles
  }
}

TEST(Tray, HintedSearchGivesTheSameDistanceAsTheFullSearch) {
  // The contact pass passes the triangle found closest in the previous step as a hint; the
  // bounding-sphere culling that it enables must not change any distance or normal.
  TraySpec t;
  t.mesh_size = 60.0;
  t.curvature_segments = 12;
  const TrayMolds m = make_tray_molds(t);
  const ToolGeometry g(mesh_tool("lower", m.lower), 6.0);
  std::uint64_t state = 12345;
  const auto uniform = [&](double lo, double hi) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    return lo + (hi - lo) * static_cast<double>(state >> 11) / 9007199254740992.0;
  };
  int finite = 0;
  std::int32_t hint = -1;
  for (int i = 0; i < 20000; ++i) {
    // Points near the mold: on a random triangle, moved along z by up to +-8 mm.
    const auto& tri = m.lower.triangles[static_cast<std::size_t>(uniform(0.0, 1.0) * (m.lower.triangles.size() - 1))];
    double p[3];
    for (int d = 0; d < 3; ++d) p[d] = (m.lower.vertices[tri[0]][d] + m.lower.vertices[tri[1]][d] + m.lower.vertices[tri[2]][d]) / 3.0;
    p[0] += uniform(-10.0, 10.0);
    p[1] += uniform(-10.0, 10.0);
    p[2] += uniform(-8.0, 8.0);
    double n0[3], n1[3];
    if (i % 3 == 0) hint = -1;  // a stale hint from the previous point otherwise
    const double d0 = g.signed_distance(p, n0);
    const double d1 = g.signed_distance(p, n1, &hint);
    if (std::isinf(d0)) {
      EXPECT_TRUE(std::isinf(d1));
      continue;
    }
    ++finite;
    ASSERT_NEAR(d1, d0, 1e-12) << i;
    if (std::abs(d0) > 1e-6) {
      for (int d = 0; d < 3; ++d) ASSERT_NEAR(n1[d], n0[d], 1e-9) << i;
    }
    EXPECT_GE(hint, 0);
  }
  EXPECT_GT(finite, 5000);
  // Nodes in contact: within 0.02 mm of a random triangle (random point inside it), hinted with
  // that triangle: the settled-in-face shortcut must agree with the full scan.
  int settled = 0;
  for (int i = 0; i < 20000; ++i) {
    const std::size_t k = static_cast<std::size_t>(uniform(0.0, 1.0) * (m.lower.triangles.size() - 1));
    const auto& tri = m.lower.triangles[k];
    double u = uniform(0.0, 1.0), v = uniform(0.0, 1.0);
    if (u + v > 1.0) u = 1.0 - u, v = 1.0 - v;
    const auto& A = m.lower.vertices[tri[0]];
    const auto& B = m.lower.vertices[tri[1]];
    const auto& C = m.lower.vertices[tri[2]];
    const double e1[3] = {B[0] - A[0], B[1] - A[1], B[2] - A[2]}, e2[3] = {C[0] - A[0], C[1] - A[1], C[2] - A[2]};
    double nn[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    const double ln = std::sqrt(nn[0] * nn[0] + nn[1] * nn[1] + nn[2] * nn[2]);
    const double off = uniform(-0.02, 0.02);
    double p[3];
    for (int d = 0; d < 3; ++d) p[d] = A[d] + u * e1[d] + v * e2[d] + off * nn[d] / ln;
    double n0[3], n1[3];
    std::int32_t h = static_cast<std::int32_t>(k);
    const double d0 = g.signed_distance(p, n0);
    const double d1 = g.signed_distance(p, n1, &h);
    ASSERT_NEAR(d1, d0, 1e-12) << i;
    for (int d = 0; d < 3; ++d) {
      ASSERT_NEAR(n1[d], n0[d], 1e-9) << i;
    }
    settled += h == static_cast<std::int32_t>(k);
  }
  EXPECT_GT(settled, 10000);
}

/// The tray of the small-tray test (tests/support/run_case.hpp SMALL_TRAY): quick to mesh.
TraySpec small_tray() {
  TraySpec t;
  t.length = 500.0, t.width = 400.0, t.depth = 40.0, t.flange_width = 80.0, t.corner_radius = 30.0;
  t.bottom_fillet = 10.0, t.flange_fillet = 6.0, t.mesh_size = 15.0;
  return t;
}

/// Largest angle (deg) between the normals of two triangles sharing an edge: on a smooth
/// (tangent-continuous) mold, the facet kink of the triangulation.
double largest_kink_deg(const TriangleSurface& s) {
  std::map<std::pair<std::int32_t, std::int32_t>, std::size_t> first;
  double worst = 0.0;
  const auto normal = [&](std::size_t t) {
    const auto& v = s.vertices;
    const auto& q = s.triangles[t];
    double a[3], b[3];
    for (int d = 0; d < 3; ++d) a[d] = v[q[1]][d] - v[q[0]][d], b[d] = v[q[2]][d] - v[q[0]][d];
    std::array<double, 3> n{a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    const double l = std::hypot(n[0], n[1], n[2]);
    for (double& c : n) c /= l;
    return n;
  };
  for (std::size_t t = 0; t < s.triangles.size(); ++t)
    for (int e = 0; e < 3; ++e) {
      const std::int32_t i = s.triangles[t][e], j = s.triangles[t][(e + 1) % 3];
      const auto key = std::minmax(i, j);
      const auto [it, fresh] = first.emplace(key, t);
      if (fresh) continue;
      const auto n0 = normal(it->second), n1 = normal(t);
      const double c = std::clamp(n0[0] * n1[0] + n0[1] * n1[1] + n0[2] * n1[2], -1.0, 1.0);
      worst = std::max(worst, std::acos(c) * 180.0 / M_PI);
    }
  return worst;
}

TEST(Tray, CurvedFacesAreTriangulatedToTheirSegmentCount) {
  // The molds are tangent-continuous (every edge is filleted), so the only kinks are those of
  // the triangulation. On a fillet of radius r cut into N facets per full circle, adjacent
  // facets meet at 360/N deg and the chordal deviation is r (1 - cos(pi/N)): 24 gives 15 deg
  // and 0.086 mm on the 10 mm flange fillet (12: 30 deg, 0.34 mm). gmsh sizes by curvature
  // only approximately (isotropic triangles across the fillet's strip): 1.6 x 360/N is allowed.
  TraySpec t = small_tray();
  for (const int n : {12, 24}) {
    t.curvature_segments = n;
    const TrayMolds m = make_tray_molds(t);
    const double kl = largest_kink_deg(m.lower), ku = largest_kink_deg(m.upper);
    EXPECT_LT(kl, 1.6 * 360.0 / n) << n;
    EXPECT_LT(ku, 1.6 * 360.0 / n) << n;
    if (n == 24) {
      // and finer than the 12-segment triangulation could be: its facets meet at >= 30 deg
      EXPECT_LT(std::max(kl, ku), 30.0);
    } else {
      EXPECT_GT(std::max(kl, ku), 24.0);
    }
  }
  t.curvature_segments = 4;
  EXPECT_NE(error_of(t).find("tray.curvature_segments = 4"), std::string::npos) << error_of(t);
}

TEST(Tray, QuarterModelMoldsAreCutBeyondTheSymmetryPlanesAndAgreeWithTheFullOnes) {
  // A quarter model keeps x >= -2 h, y >= -2 h of the molds (h = tray.mesh_size): about a
  // quarter of the triangles, one rim (no holes), and the same surface where the charge is.
  TraySpec t = small_tray();
  const TrayMolds full = make_tray_molds(t);
  t.clip_x = t.clip_y = true;
  const TrayMolds quarter = make_tray_molds(t);
  for (const auto* pair : {&quarter.lower, &quarter.upper}) {
    EXPECT_NO_THROW(validate_surface("quarter", *pair));
    for (const auto& v : pair->vertices) {
      ASSERT_GE(v[0], -2.0 * t.mesh_size - 1e-6);
      ASSERT_GE(v[1], -2.0 * t.mesh_size - 1e-6);
    }
  }
  EXPECT_LT(quarter.lower.triangles.size(), 0.4 * full.lower.triangles.size());
  EXPECT_GT(quarter.lower.triangles.size(), 0.2 * full.lower.triangles.size());
  const ToolGeometry gf(mesh_tool("full", full.lower), 10.0), gq(mesh_tool("quarter", quarter.lower), 10.0);
  // Points above the quarter's lower mold, on the symmetry planes too: the distances agree to
  // the chordal deviation of the two triangulations (curvature_segments = 24: 0.05 mm on the
  // 6 mm flange fillet; 0.1 allowed).
  int checked = 0;
  for (double x = 0.0; x <= 240.0; x += 12.5)
    for (double y = 0.0; y <= 190.0; y += 12.5) {
      for (const double z : {2.0, 20.0, 38.0}) {
        const double p[3] = {x, y, z};
        double n0[3], n1[3];
        const double d0 = gf.signed_distance(p, n0), d1 = gq.signed_distance(p, n1);
        if (!std::isfinite(d0) || std::abs(d0) > 8.0) continue;
        ASSERT_TRUE(std::isfinite(d1)) << x << " " << y << " " << z;
        EXPECT_NEAR(d1, d0, 0.1) << x << " " << y << " " << z;
        ++checked;
      }
    }
  EXPECT_GT(checked, 50);
}

TEST(Tray, ImpossibleParametersNameTheKey) {
  TraySpec t;
  t.bottom_fillet = 80.0;
  EXPECT_NE(error_of(t).find("tray.bottom_fillet = 80"), std::string::npos) << error_of(t);
  t = TraySpec{};
  t.flange_width = 700.0;
  EXPECT_NE(error_of(t).find("tray.flange_width = 700"), std::string::npos) << error_of(t);
  t = TraySpec{};
  t.draft_angle = 0.0;
  EXPECT_NE(error_of(t).find("tray.draft_angle"), std::string::npos);
  t = TraySpec{};
  t.corner_radius = 2.0;
  EXPECT_NE(error_of(t).find("tray.corner_radius"), std::string::npos);
}

TEST(Charge, DefaultMeshReproducesTheSeedElementCountAndSymmetryQuarters) {
  const std::vector<LayerSpec> stack{{1.0, 1}, {2.0, 2}, {1.0, 1}};
  const Mesh full = make_charge_mesh({ChargeSpec{}}, stack, 70.0, Symmetry::none);
  EXPECT_NEAR(static_cast<double>(full.n_elements()) / 196752.0, 1.0, 0.05);  // the seed's mesh, within 5 %
  const Mesh q = make_charge_mesh({ChargeSpec{}}, stack, 70.0, Symmetry::quarter);
  EXPECT_EQ(4 * q.n_elements(), full.n_elements());
  EXPECT_FALSE(q.node_sets.at("x0").empty());
  EXPECT_FALSE(q.node_sets.at("y0").empty());
  // Layers share nodes at their interfaces: nodes = (nx + 1)(ny + 1)(layers' divisions + 1).
  EXPECT_EQ(q.n_nodes(), static_cast<std::size_t>(141 * 91 * 5));
  const auto [zmin, zmax] = std::minmax_element(q.z.begin(), q.z.end());
  EXPECT_NEAR(*zmin, 70.0, 1e-9);
  EXPECT_NEAR(*zmax, 74.0, 1e-9);
  int wft = 0;
  for (int l : q.layer) wft += l == 1;
  EXPECT_EQ(2 * wft, static_cast<int>(q.n_elements()));  // 2 of the 4 element rows are WFT
}

TEST(Charge, SceneChargeWithChamferedCornersReproducesTheSeedElementCount) {
  // The battery-carrier scene's charge: 1400 x 900 mm, corners cut by 100 mm, unstructured
  // quadrilaterals at 5.4 mm (mean area 25 mm^2): within 5 % of the seed's 196,752 hexahedra
  // (measured 198,560), and the quarter model a quarter of it within 2 % (unstructured).
  ChargeSpec c;
  c.corner_chamfer = 100.0;
  c.mesh_size = 5.4;
  const std::vector<LayerSpec> stack{{1.0, 1}, {2.0, 2}, {1.0, 1}};
  const Mesh q = make_charge_mesh({c}, stack, 70.0, Symmetry::quarter);
  EXPECT_NEAR(4.0 * static_cast<double>(q.n_elements()) / 196752.0, 1.0, 0.05);
  EXPECT_EQ(q.hex.size(), 8 * q.n_elements());
}

TEST(Charge, PolygonChargeIsAllHexahedra) {
  ChargeSpec c;
  c.shape = "polygon";
  c.points = {{0, 0}, {200, 0}, {260, 120}, {100, 180}, {-40, 90}};
  c.mesh_size = 20.0;
  const Mesh m = make_charge_mesh({c}, {{2.0, 2}}, 0.0, Symmetry::none);
  EXPECT_GT(m.n_elements(), 50u);
  EXPECT_EQ(m.hex.size(), 8 * m.n_elements());
}

TEST(Charge, SymmetricPolygonIsClippedToTheQuarter) {
  // A chamfered rectangle (an octagon, the corners cut by 100 mm): the quarter model meshes its
  // part in x >= 0, y >= 0, whose area is a quarter of the octagon's (exact: the mesh is planar
  // with straight boundary segments; round-off 1e-9).
  ChargeSpec c;
  c.shape = "polygon";
  c.points = {{700, -350}, {700, 350}, {600, 450}, {-600, 450}, {-700, 350}, {-700, -350}, {-600, -450}, {600, -450}};
  c.mesh_size = 25.0;
  const Mesh q = make_charge_mesh({c}, {{2.0, 1}}, 0.0, Symmetry::quarter);
  double area = 0.0;
  for (std::size_t e = 0; e < q.n_elements(); ++e) {  // bottom face 0-1-2-3 of each hexahedron
    const std::int32_t* h = &q.hex[8 * e];
    const double ax = q.x[h[2]] - q.x[h[0]], ay = q.y[h[2]] - q.y[h[0]], bx = q.x[h[3]] - q.x[h[1]], by = q.y[h[3]] - q.y[h[1]];
    area += 0.5 * std::abs(ax * by - ay * bx);
  }
  const double octagon = 1400.0 * 900.0 - 4 * 0.5 * 100.0 * 100.0;
  EXPECT_NEAR(area / (0.25 * octagon), 1.0, 1e-9);
  EXPECT_FALSE(q.node_sets.at("x0").empty());
  EXPECT_FALSE(q.node_sets.at("y0").empty());
  for (double x : q.x) EXPECT_GE(x, -1e-9);
  for (double y : q.y) EXPECT_GE(y, -1e-9);
  // The same octagon as a rectangle with corner_chamfer = 100 mm, full model.
  ChargeSpec r;
  r.length = 1400.0;
  r.width = 900.0;
  r.corner_chamfer = 100.0;
  r.mesh_size = 25.0;
  const Mesh f = make_charge_mesh({r}, {{2.0, 1}}, 0.0, Symmetry::none);
  double area_f = 0.0;
  for (std::size_t e = 0; e < f.n_elements(); ++e) {
    const std::int32_t* h = &f.hex[8 * e];
    const double ax = f.x[h[2]] - f.x[h[0]], ay = f.y[h[2]] - f.y[h[0]], bx = f.x[h[3]] - f.x[h[1]], by = f.y[h[3]] - f.y[h[1]];
    area_f += 0.5 * std::abs(ax * by - ay * bx);
  }
  EXPECT_NEAR(area_f / octagon, 1.0, 1e-9);
  r.corner_chamfer = 450.0;  // half the shorter side: nothing left of the edge
  EXPECT_THROW(make_charge_mesh({r}, {{2.0, 1}}, 0.0, Symmetry::none), std::invalid_argument);
  // A polygon that is not symmetric about x = 0 cannot be a quarter model.
  c.points[0][0] = 720.0;
  EXPECT_THROW(make_charge_mesh({c}, {{2.0, 1}}, 0.0, Symmetry::quarter), std::invalid_argument);
}

TEST(Charge, ChargeOutsideTheMoldIsAnError) {
  const std::string text = R"(
[mesh]
type = "charge"
[tray]
mold = "tray"
mesh_size = 80.0
curvature_segments = 12
[[charges]]
length = 1400.0
width = 900.0
center = [400.0, 0.0]
mesh_size = 50.0
[[layers]]
material = "lft"
thickness = 4.0
[materials.lft]
type = "suspension"
)";
  try {
    geometry::make_model(app::parse_case(text, "case.toml"));
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("reaches outside the tray"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lamiflow::geometry
