/// Signed distance of meshed tools at sharp edges and vertices (issue 8, stability stress
/// tests): the side of a point whose closest point is an edge or a vertex must not depend on
/// which of the triangles sharing it is found first. Before the angle-weighted pseudo-normal,
/// a point outside a 60-degree knife edge (face normals 120 degrees apart) was reported inside
/// when the far flank came first in the cell list: a charge hovering above the edge was
/// rejected as "starts inside the tool", and a node near the edge was pulled onto it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "core/contact/rigid_tool.hpp"

namespace lamiflow {
namespace {

const double S3 = std::sqrt(3.0);

/// The ridge z = -k |x| (|x| <= w, y in [-1, 3]), counter-clockwise seen from above; k < 0
/// gives a V-groove z = |k| |x| (a concave edge). left_first: the x < 0 flank is listed first.
TriangleSurface ridge(double k, bool left_first) {
  TriangleSurface s;
  const double w = 6.0;
  for (int j = 0; j <= 4; ++j) {
    const double y = -1.0 + j;
    s.vertices.push_back({-w, y, -k * w});
    s.vertices.push_back({0.0, y, 0.0});
    s.vertices.push_back({w, y, -k * w});
  }
  const auto id = [](int j, int i) { return static_cast<std::int32_t>(3 * j + i); };
  std::vector<std::array<std::int32_t, 3>> left, right;
  for (int j = 0; j < 4; ++j) {
    left.push_back({id(j, 0), id(j, 1), id(j + 1, 1)});
    left.push_back({id(j, 0), id(j + 1, 1), id(j + 1, 0)});
    right.push_back({id(j, 1), id(j, 2), id(j + 1, 2)});
    right.push_back({id(j, 1), id(j + 1, 2), id(j + 1, 1)});
  }
  for (const auto& t : left_first ? left : right) s.triangles.push_back(t);
  for (const auto& t : left_first ? right : left) s.triangles.push_back(t);
  return s;
}

/// Exact signed distance (in the xz-plane) to the profile z = -k |x|: positive above it.
double exact_ridge_distance(double k, double x, double z) {
  const double l = std::sqrt(1.0 + k * k);
  double d = 1e300;
  for (double sx : {-1.0, 1.0}) {
    const double r[2] = {sx / l, -k / l};  // unit direction of the flank from the apex
    const double t = std::max(0.0, x * r[0] + z * r[1]);
    d = std::min(d, std::hypot(x - t * r[0], z - t * r[1]));
  }
  return z >= -k * std::abs(x) ? d : -d;
}

ToolGeometry make_tool(TriangleSurface s) {
  ToolSpec t;
  t.name = "ridge";
  t.shape = ToolShape::mesh;
  t.surface = std::move(s);
  return ToolGeometry(t, 2.0);
}

void expect_exact_around_edge(double k) {
  for (bool left_first : {true, false}) {
    const ToolGeometry g = make_tool(ridge(k, left_first));
    // y = 0: the closest point is a mesh vertex (6 triangles); y = 0.5: inside an edge (2).
    for (double y : {0.0, 0.5})
      for (int i = -10; i <= 10; ++i)
        for (int j = -10; j <= 10; ++j) {
          const double x = 0.1 * i + 0.013, z = 0.1 * j + 0.007;  // off the surface and the axis
          const double p[3] = {x, y, z};
          double n[3];
          const double d = g.signed_distance(p, n);
          const double e = exact_ridge_distance(k, x, z);
          // 1e-12 mm: round-off of the closest-point construction on ~10 mm triangles.
          ASSERT_NEAR(d, e, 1e-12) << "k " << k << " left_first " << left_first << " at (" << x << ", " << y << ", " << z << ")";
          // The contact normal is the unit direction from the closest point (the distance gradient).
          EXPECT_NEAR(std::hypot(n[0], n[1], n[2]), 1.0, 1e-12);
        }
  }
}

TEST(SharpEdgeContact, KnifeEdgeRidgeSignIsExactForEitherTriangleOrder) {
  expect_exact_around_edge(S3);        // 60-degree convex edge, normals 120 degrees apart
  expect_exact_around_edge(6.0);       // 19-degree knife edge
}

TEST(SharpEdgeContact, VGrooveSignIsExactForEitherTriangleOrder) {
  expect_exact_around_edge(-S3);       // concave 120-degree groove (inside points near the edge)
}

TEST(SharpEdgeContact, PyramidTipSide) {
  // A steep square pyramid z = -3 max(|x|, |y|): a convex vertex shared by four faces whose
  // normals are 143 degrees apart across the tip. Points above the tip (closest point the
  // vertex) are outside, points under the surface inside, whatever the triangle order.
  const double k = 3.0, a = 2.0;
  const std::array<double, 3> c[4] = {{a, -a, -k * a}, {a, a, -k * a}, {-a, a, -k * a}, {-a, -a, -k * a}};
  for (int first = 0; first < 4; ++first) {
    TriangleSurface s;
    s.vertices = {{0.0, 0.0, 0.0}, c[0], c[1], c[2], c[3]};
    for (int f = 0; f < 4; ++f) {
      const int i = (first + f) % 4;
      s.triangles.push_back({0, 1 + i, 1 + (i + 1) % 4});
    }
    const ToolGeometry g = make_tool(s);
    for (int i = -8; i <= 8; ++i)
      for (int j = -8; j <= 8; ++j)
        for (int m = -8; m <= 8; ++m) {
          const double p[3] = {0.05 * i + 0.003, 0.05 * j - 0.002, 0.05 * m + 0.001};
          const double surface = -k * std::max(std::abs(p[0]), std::abs(p[1]));
          double n[3];
          const double d = g.signed_distance(p, n);
          ASSERT_EQ(d >= 0.0, p[2] >= surface) << "first face " << first << " at (" << p[0] << ", " << p[1] << ", " << p[2] << ")";
        }
    // Straight above the tip the closest point is the vertex itself.
    for (double z : {0.05, 0.3, 1.0}) {
      const double p[3] = {0.0, 0.0, z};
      double n[3];
      EXPECT_NEAR(g.signed_distance(p, n), z, 1e-12) << "first face " << first;
    }
  }
}

}  // namespace
}  // namespace lamiflow
