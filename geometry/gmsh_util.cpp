#include "geometry/gmsh_util.hpp"

#include <algorithm>
#include <map>
#include <utility>
#include <vector>

namespace lamiflow::geometry {

/// Makes the triangle orientation consistent across the surface by propagation over shared
/// edges (gmsh orients each CAD face on its own), then flips everything if the area-weighted
/// normal points away from `towards` (the working side).
void orient_consistently(TriangleSurface& s, const std::array<double, 3>& towards) {
  std::map<std::pair<std::int32_t, std::int32_t>, std::vector<std::size_t>> edges;
  for (std::size_t t = 0; t < s.triangles.size(); ++t)
    for (int a = 0; a < 3; ++a) {
      const std::int32_t i = s.triangles[t][a], j = s.triangles[t][(a + 1) % 3];
      edges[{std::min(i, j), std::max(i, j)}].push_back(t);
    }
  const auto has_directed = [&](std::size_t t, std::int32_t i, std::int32_t j) {
    for (int a = 0; a < 3; ++a)
      if (s.triangles[t][a] == i && s.triangles[t][(a + 1) % 3] == j) return true;
    return false;
  };
  std::vector<char> done(s.triangles.size(), 0);
  for (std::size_t seed = 0; seed < s.triangles.size(); ++seed) {
    if (done[seed]) continue;
    done[seed] = 1;
    std::vector<std::size_t> stack{seed};
    while (!stack.empty()) {
      const std::size_t t = stack.back();
      stack.pop_back();
      for (int a = 0; a < 3; ++a) {
        const std::int32_t i = s.triangles[t][a], j = s.triangles[t][(a + 1) % 3];
        for (std::size_t u : edges[{std::min(i, j), std::max(i, j)}]) {
          if (u == t || done[u]) continue;
          // A consistent neighbour runs the shared edge the other way (j -> i).
          if (has_directed(u, i, j)) std::swap(s.triangles[u][1], s.triangles[u][2]);
          done[u] = 1;
          stack.push_back(u);
        }
      }
    }
  }
  double dir = 0.0;
  for (const auto& tri : s.triangles) {
    const auto& a = s.vertices[tri[0]];
    const auto& b = s.vertices[tri[1]];
    const auto& c = s.vertices[tri[2]];
    const double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, v[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
    dir += (u[1] * v[2] - u[2] * v[1]) * towards[0] + (u[2] * v[0] - u[0] * v[2]) * towards[1] + (u[0] * v[1] - u[1] * v[0]) * towards[2];
  }
  if (dir < 0.0)
    for (auto& tri : s.triangles) std::swap(tri[1], tri[2]);
}

}  // namespace lamiflow::geometry
