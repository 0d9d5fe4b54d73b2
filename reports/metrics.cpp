#include "reports/metrics.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <stdexcept>

#include <Eigen/Dense>
#include <fmt/format.h>

#include "core/element/hex8.hpp"
#include "core/numeric/interp.hpp"
#include "reports/results_file.hpp"

namespace lamiflow::reports {
namespace {

using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
Vec3 point(std::span<const double> x, std::int64_t i) { return {x[3 * i], x[3 * i + 1], x[3 * i + 2]}; }

/// Local node coordinates of the VTK hexahedron (signs of xi, eta, zeta).
constexpr int HEX_SIGN[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                                {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
/// The four edges along each parametric direction.
constexpr int HEX_EDGES[3][4][2] = {{{0, 1}, {3, 2}, {4, 5}, {7, 6}},
                                    {{0, 3}, {1, 2}, {4, 7}, {5, 6}},
                                    {{0, 4}, {1, 5}, {2, 6}, {3, 7}}};

struct UnionFind {
  std::vector<std::int64_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::int64_t find(std::int64_t a) {
    while (parent[a] != a) a = parent[a] = parent[parent[a]];
    return a;
  }
  void unite(std::int64_t a, std::int64_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

/// Jacobian dx/dxi at the centroid, columns = parametric directions.
Eigen::Matrix3d centroid_jacobian(std::span<const double> x, const std::int64_t* hex) {
  Eigen::Matrix3d j = Eigen::Matrix3d::Zero();
  for (int a = 0; a < 8; ++a)
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) j(r, c) += x[3 * hex[a] + r] * HEX_SIGN[a][c] * 0.125;
  return j;
}

}  // namespace

ChargeTopology build_topology(std::span<const double> nodes, std::span<const std::int64_t> hex) {
  ChargeTopology t;
  const std::size_t n = nodes.size() / 3, m = hex.size() / 8;
  if (n == 0 || m == 0) return t;
  for (int d = 0; d < 3; ++d) {
    t.bbox_min[d] = std::numeric_limits<double>::infinity();
    t.bbox_max[d] = -std::numeric_limits<double>::infinity();
  }
  for (std::size_t i = 0; i < n; ++i)
    for (int d = 0; d < 3; ++d) {
      t.bbox_min[d] = std::min(t.bbox_min[d], nodes[3 * i + d]);
      t.bbox_max[d] = std::max(t.bbox_max[d], nodes[3 * i + d]);
    }
  int ax = 0;
  for (int d = 1; d < 3; ++d)
    if (t.bbox_max[d] - t.bbox_min[d] < t.bbox_max[ax] - t.bbox_min[ax]) ax = d;
  t.stack_axis = ax;
  t.initial_thickness = t.bbox_max[ax] - t.bbox_min[ax];
  // Through-thickness direction of each element: the parametric direction whose edges are the
  // most aligned with the stack axis; their edges join nodes into columns.
  UnionFind uf(n);
  std::vector<std::int8_t> dir(m);
  double in_plane = 0.0;
  std::size_t n_in_plane = 0;
  for (std::size_t e = 0; e < m; ++e) {
    const std::int64_t* h = &hex[8 * e];
    double best = -1.0;
    for (int d = 0; d < 3; ++d) {
      double along = 0.0, len = 0.0;
      for (const auto& ed : HEX_EDGES[d]) {
        const Vec3 v = sub(point(nodes, h[ed[1]]), point(nodes, h[ed[0]]));
        along += std::abs(v[ax]);
        len += norm(v);
      }
      const double c = len > 0 ? along / len : 0.0;
      if (c > best) best = c, dir[e] = static_cast<std::int8_t>(d);
    }
    for (const auto& ed : HEX_EDGES[dir[e]]) uf.unite(h[ed[0]], h[ed[1]]);
    for (int d = 0; d < 3; ++d) {
      if (d == dir[e]) continue;
      for (const auto& ed : HEX_EDGES[d]) in_plane += norm(sub(point(nodes, h[ed[1]]), point(nodes, h[ed[0]])));
      n_in_plane += 4;
    }
  }
  t.element_size = n_in_plane ? in_plane / static_cast<double>(n_in_plane) : 0.0;
  // Columns: renumber the union-find roots, nodes sorted by the reference stack coordinate.
  t.node_column.assign(n, -1);
  std::int32_t n_col = 0;
  std::vector<std::int32_t> root_id(n, -1);
  for (std::size_t i = 0; i < n; ++i) {
    const std::int64_t r = uf.find(static_cast<std::int64_t>(i));
    if (root_id[r] < 0) root_id[r] = n_col++;
    t.node_column[i] = root_id[r];
  }
  t.column_offsets.assign(static_cast<std::size_t>(n_col) + 1, 0);
  for (std::size_t i = 0; i < n; ++i) ++t.column_offsets[t.node_column[i] + 1];
  std::partial_sum(t.column_offsets.begin(), t.column_offsets.end(), t.column_offsets.begin());
  t.column_nodes.resize(n);
  {
    std::vector<std::int64_t> fill(t.column_offsets.begin(), t.column_offsets.end() - 1);
    for (std::size_t i = 0; i < n; ++i) t.column_nodes[fill[t.node_column[i]]++] = static_cast<std::int64_t>(i);
  }
  for (std::int32_t c = 0; c < n_col; ++c)
    std::sort(t.column_nodes.begin() + t.column_offsets[c], t.column_nodes.begin() + t.column_offsets[c + 1],
              [&](std::int64_t a, std::int64_t b) { return nodes[3 * a + ax] < nodes[3 * b + ax]; });
  // Stacks: elements on the same (sorted) set of columns.
  std::vector<std::array<std::int32_t, 4>> keys(m);
  for (std::size_t e = 0; e < m; ++e) {
    const std::int64_t* h = &hex[8 * e];
    std::array<std::int32_t, 8> cols;
    for (int a = 0; a < 8; ++a) cols[a] = t.node_column[h[a]];
    std::sort(cols.begin(), cols.end());
    const auto end = std::unique(cols.begin(), cols.end());
    std::array<std::int32_t, 4> k{-1, -1, -1, -1};
    for (auto it = cols.begin(); it != end && it - cols.begin() < 4; ++it) k[it - cols.begin()] = *it;
    keys[e] = k;
  }
  std::vector<std::int64_t> order(m);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::int64_t a, std::int64_t b) { return keys[a] < keys[b]; });
  t.element_stack.assign(m, -1);
  std::int32_t n_stack = 0;
  for (std::size_t i = 0; i < m; ++i) {
    if (i > 0 && keys[order[i]] != keys[order[i - 1]]) ++n_stack;
    t.element_stack[order[i]] = n_stack;
  }
  ++n_stack;
  std::vector<double> centre(m, 0.0);
  for (std::size_t e = 0; e < m; ++e)
    for (int a = 0; a < 8; ++a) centre[e] += nodes[3 * hex[8 * e + a] + ax] / 8.0;
  t.stack_offsets.assign(static_cast<std::size_t>(n_stack) + 1, 0);
  for (std::size_t e = 0; e < m; ++e) ++t.stack_offsets[t.element_stack[e] + 1];
  std::partial_sum(t.stack_offsets.begin(), t.stack_offsets.end(), t.stack_offsets.begin());
  t.stack_elements.resize(m);
  {
    std::vector<std::int64_t> fill(t.stack_offsets.begin(), t.stack_offsets.end() - 1);
    for (std::size_t e = 0; e < m; ++e) t.stack_elements[fill[t.element_stack[e]]++] = static_cast<std::int64_t>(e);
  }
  for (std::int32_t s = 0; s < n_stack; ++s)
    std::sort(t.stack_elements.begin() + t.stack_offsets[s], t.stack_elements.begin() + t.stack_offsets[s + 1],
              [&](std::int64_t a, std::int64_t b) { return centre[a] < centre[b]; });
  // Column neighbours: columns that share an element.
  std::vector<std::pair<std::int32_t, std::int32_t>> pairs;
  pairs.reserve(12 * static_cast<std::size_t>(n_stack));
  for (std::int32_t s = 0; s < n_stack; ++s) {
    const auto& k = keys[t.stack_elements[t.stack_offsets[s]]];
    for (int a = 0; a < 4; ++a)
      for (int b = 0; b < 4; ++b)
        if (a != b && k[a] >= 0 && k[b] >= 0) pairs.emplace_back(k[a], k[b]);
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  t.neighbour_offsets.assign(static_cast<std::size_t>(n_col) + 1, 0);
  for (const auto& p : pairs) ++t.neighbour_offsets[p.first + 1];
  std::partial_sum(t.neighbour_offsets.begin(), t.neighbour_offsets.end(), t.neighbour_offsets.begin());
  t.neighbours.resize(pairs.size());
  for (std::size_t i = 0; i < pairs.size(); ++i) t.neighbours[i] = pairs[i].second;
  // Top and bottom faces of each element: of the two faces across its through-thickness
  // direction, the one with the larger reference stack coordinate is the top.
  t.top_face.resize(m);
  t.bottom_face.resize(m);
  for (std::size_t e = 0; e < m; ++e) {
    const int f0 = 2 * dir[e], f1 = f0 + 1;
    double c0 = 0, c1 = 0;
    for (int a = 0; a < 4; ++a) {
      c0 += nodes[3 * hex[8 * e + HEX_FACES[f0][a]] + ax];
      c1 += nodes[3 * hex[8 * e + HEX_FACES[f1][a]] + ax];
    }
    t.top_face[e] = static_cast<std::int8_t>(c1 >= c0 ? f1 : f0);
    t.bottom_face[e] = static_cast<std::int8_t>(c1 >= c0 ? f0 : f1);
  }
  // Boundary faces: faces of exactly one element (sorted node quadruples).
  std::vector<std::array<std::int64_t, 4>> fk(6 * m);
  for (std::size_t e = 0; e < m; ++e)
    for (int f = 0; f < 6; ++f) {
      std::array<std::int64_t, 4> k;
      for (int a = 0; a < 4; ++a) k[a] = hex[8 * e + HEX_FACES[f][a]];
      std::sort(k.begin(), k.end());
      fk[6 * e + f] = k;
    }
  std::vector<std::int64_t> fo(6 * m);
  std::iota(fo.begin(), fo.end(), 0);
  std::sort(fo.begin(), fo.end(), [&](std::int64_t a, std::int64_t b) { return fk[a] < fk[b] || (fk[a] == fk[b] && a < b); });
  for (std::size_t i = 0; i < fo.size();) {
    std::size_t j = i + 1;
    while (j < fo.size() && fk[fo[j]] == fk[fo[i]]) ++j;
    if (j - i == 1) {
      const std::int64_t e = fo[i] / 6;
      const int f = static_cast<int>(fo[i] % 6);
      const std::int64_t* h = &hex[8 * e];
      const Vec3 nrm = cross(sub(point(nodes, h[HEX_FACES[f][2]]), point(nodes, h[HEX_FACES[f][0]])),
                             sub(point(nodes, h[HEX_FACES[f][3]]), point(nodes, h[HEX_FACES[f][1]])));
      const double len = norm(nrm);
      const double c = len > 0 ? nrm[ax] / len : 0.0;
      t.boundary_element.push_back(e);
      t.boundary_face.push_back(static_cast<std::int8_t>(f));
      t.boundary_skin.push_back(static_cast<std::int8_t>(c > 0.7 ? 1 : (c < -0.7 ? -1 : 0)));
    }
    i = j;
  }
  return t;
}

PrincipalFibre principal_fibre(std::span<const double> a) {
  const std::size_t m = a.size() / 6;
  PrincipalFibre p;
  p.lambda1.resize(m);
  p.direction.resize(3 * m);
#pragma omp parallel for schedule(static) if (m > 20000)
  for (std::size_t e = 0; e < m; ++e) {
    const double* v = &a[6 * e];
    Eigen::Matrix3d A;
    A << v[0], v[3], v[4], v[3], v[1], v[5], v[4], v[5], v[2];
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
    es.computeDirect(A);
    Eigen::Vector3d d = es.eigenvectors().col(2);
    const double tol = 1e-9;
    const double s = std::abs(d[0]) > tol ? d[0] : (std::abs(d[1]) > tol ? d[1] : d[2]);
    if (s < 0) d = -d;
    p.lambda1[e] = es.eigenvalues()[2];
    for (int k = 0; k < 3; ++k) p.direction[3 * e + k] = d[k];
  }
  return p;
}

std::vector<double> column_thickness(const ChargeTopology& t, std::span<const double> x) {
  std::vector<double> th(t.n_columns(), 0.0);
  for (std::size_t c = 0; c < t.n_columns(); ++c)
    for (std::int64_t i = t.column_offsets[c] + 1; i < t.column_offsets[c + 1]; ++i)
      th[c] += norm(sub(point(x, t.column_nodes[i]), point(x, t.column_nodes[i - 1])));
  return th;
}

std::vector<double> wrinkling(const ChargeTopology& t, std::span<const double> x, std::span<const double> cp) {
  const std::size_t nc = t.n_columns();
  std::vector<Vec3> mid(nc, Vec3{0, 0, 0});
  for (std::size_t c = 0; c < nc; ++c) {
    const double k = static_cast<double>(t.column_offsets[c + 1] - t.column_offsets[c]);
    for (std::int64_t i = t.column_offsets[c]; i < t.column_offsets[c + 1]; ++i)
      for (int d = 0; d < 3; ++d) mid[c][d] += x[3 * t.column_nodes[i] + d] / k;
  }
  std::vector<double> w(nc, NaN);
  const double t0 = t.initial_thickness > 0 ? t.initial_thickness : 1.0;
  for (std::size_t c = 0; c < nc; ++c) {
    const std::int64_t bottom = t.column_nodes[t.column_offsets[c]];
    const std::int64_t top = t.column_nodes[t.column_offsets[c + 1] - 1];
    if (!cp.empty() && cp[bottom] > 0.0 && cp[top] > 0.0) continue;  // clamped by the molds
    const std::int64_t nb0 = t.neighbour_offsets[c], nb1 = t.neighbour_offsets[c + 1];
    if (nb1 == nb0 || bottom == top) continue;
    Vec3 n = sub(point(x, top), point(x, bottom));
    const double len = norm(n);
    if (len <= 0) continue;
    for (double& v : n) v /= len;
    Vec3 avg{0, 0, 0};
    for (std::int64_t i = nb0; i < nb1; ++i)
      for (int d = 0; d < 3; ++d) avg[d] += mid[t.neighbours[i]][d] / static_cast<double>(nb1 - nb0);
    w[c] = std::abs(dot(n, sub(mid[c], avg))) / t0;
  }
  return w;
}

std::vector<double> scaled_jacobian(std::span<const std::int64_t> hex, std::span<const double> x) {
  // The solver's own measure (hex8::corner_scaled_jacobian), so the report and the run's
  // element-quality check agree.
  const std::size_t m = hex.size() / 8;
  std::vector<double> q(m);
#pragma omp parallel for schedule(static) if (m > 20000)
  for (std::size_t e = 0; e < m; ++e) {
    double px[8], py[8], pz[8];
    for (int a = 0; a < 8; ++a) {
      const auto n = static_cast<std::size_t>(hex[8 * e + a]);
      px[a] = x[3 * n];
      py[a] = x[3 * n + 1];
      pz[a] = x[3 * n + 2];
    }
    q[e] = hex8::corner_scaled_jacobian(px, py, pz);
  }
  return q;
}

std::vector<double> wft_shear_angle(std::span<const double> X, std::span<const std::int64_t> hex,
                                    std::span<const double> x, std::span<const double> warp) {
  const std::size_t m = hex.size() / 8;
  std::vector<double> g(m, NaN);
  constexpr double DEG = 180.0 / M_PI;
#pragma omp parallel for schedule(static) if (m > 20000)
  for (std::size_t e = 0; e < m; ++e) {
    if (std::isnan(warp[e])) continue;
    const Eigen::Matrix3d j0 = centroid_jacobian(X, &hex[8 * e]);
    const Eigen::Matrix3d j = centroid_jacobian(x, &hex[8 * e]);
    const Eigen::Matrix3d F = j * j0.inverse();
    const double th = warp[e] / DEG;
    const Eigen::Vector3d a = F * Eigen::Vector3d(std::cos(th), std::sin(th), 0.0);
    const Eigen::Vector3d b = F * Eigen::Vector3d(-std::sin(th), std::cos(th), 0.0);
    const double c = a.dot(b) / (a.norm() * b.norm());
    g[e] = std::asin(std::clamp(c, -1.0, 1.0)) * DEG;  // = 90 deg - angle(a, b)
  }
  return g;
}

FillResult mold_fill(const ChargeTopology& t, std::span<const std::int64_t> hex, std::span<const double> x,
                     std::span<const double> tv, std::span<const std::int64_t> tt, double tol,
                     const std::vector<HalfSpace>& region, double spacing_mm) {
  FillResult r;
  const std::size_t nt = tt.size() / 3, nf = t.boundary_element.size();
  r.triangle_covered.assign(nt, NaN);
  if (nt == 0 || nf == 0) return r;
  // Uniform grid of the charge's boundary faces (bounding boxes inflated by the tolerance).
  double lo[3], hi[3];
  for (int d = 0; d < 3; ++d) lo[d] = std::numeric_limits<double>::infinity(), hi[d] = -lo[d];
  std::vector<std::array<std::int64_t, 4>> quad(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    for (int a = 0; a < 4; ++a) {
      quad[f][a] = hex[8 * t.boundary_element[f] + HEX_FACES[t.boundary_face[f]][a]];
      for (int d = 0; d < 3; ++d) {
        lo[d] = std::min(lo[d], x[3 * quad[f][a] + d]);
        hi[d] = std::max(hi[d], x[3 * quad[f][a] + d]);
      }
    }
  }
  double cell = std::max({2.0 * t.element_size, 2.0 * tol, 1e-9});
  for (int d = 0; d < 3; ++d) lo[d] -= tol, hi[d] += tol;
  long dims[3];
  for (;;) {
    for (int d = 0; d < 3; ++d) dims[d] = std::max(1L, static_cast<long>(std::ceil((hi[d] - lo[d]) / cell)));
    if (static_cast<double>(dims[0]) * dims[1] * dims[2] <= 4e6) break;
    cell *= 1.5;
  }
  const auto cell_of = [&](int d, double v) {
    return std::clamp(static_cast<long>(std::floor((v - lo[d]) / cell)), 0L, dims[d] - 1);
  };
  std::vector<std::int64_t> cell_start(static_cast<std::size_t>(dims[0] * dims[1] * dims[2]) + 1, 0);
  std::vector<std::array<long, 6>> range(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    for (int d = 0; d < 3; ++d) {
      double a = std::numeric_limits<double>::infinity(), b = -a;
      for (int k = 0; k < 4; ++k) a = std::min(a, x[3 * quad[f][k] + d]), b = std::max(b, x[3 * quad[f][k] + d]);
      range[f][2 * d] = cell_of(d, a - tol);
      range[f][2 * d + 1] = cell_of(d, b + tol);
    }
  }
  const auto lin = [&](long i, long j, long k) { return static_cast<std::size_t>((k * dims[1] + j) * dims[0] + i); };
  const auto for_cells = [&](std::size_t f, auto&& visit) {
    for (long k = range[f][4]; k <= range[f][5]; ++k)
      for (long j = range[f][2]; j <= range[f][3]; ++j)
        for (long i = range[f][0]; i <= range[f][1]; ++i) visit(lin(i, j, k));
  };
  for (std::size_t f = 0; f < nf; ++f) for_cells(f, [&](std::size_t cid) { ++cell_start[cid + 1]; });
  std::partial_sum(cell_start.begin(), cell_start.end(), cell_start.begin());
  std::vector<std::int64_t> items(static_cast<std::size_t>(cell_start.back()));
  {
    std::vector<std::int64_t> next(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t f = 0; f < nf; ++f)
      for_cells(f, [&](std::size_t cid) { items[next[cid]++] = static_cast<std::int64_t>(f); });
  }
  // Sampling of each mold triangle: ns x ns sub-triangles, ns from the longest edge.
  const double spacing = std::max(spacing_mm > 0 ? spacing_mm : t.element_size, 1e-9);
  r.subdivisions.resize(nt);
  r.sample_offsets.assign(nt + 1, 0);
  for (std::size_t tri = 0; tri < nt; ++tri) {
    const Vec3 p0 = point(tv, tt[3 * tri]), p1 = point(tv, tt[3 * tri + 1]), p2 = point(tv, tt[3 * tri + 2]);
    const double longest = std::max({norm(sub(p1, p0)), norm(sub(p2, p0)), norm(sub(p2, p1))});
    r.subdivisions[tri] = static_cast<std::int16_t>(std::clamp(static_cast<int>(std::ceil(longest / spacing)), 1, 256));
    r.sample_offsets[tri + 1] = r.sample_offsets[tri] + static_cast<std::int64_t>(r.subdivisions[tri]) * r.subdivisions[tri];
  }
  r.sample_state.assign(static_cast<std::size_t>(r.sample_offsets.back()), 2);
  // Per triangle, summed in triangle order after the loop: a reduction over a dynamic schedule
  // adds in an order that changes from run to run, and a study's optimizer (COBYLA on a fill
  // constraint that hardly varies) turned those last-digit differences into different paths.
  std::vector<double> tri_covered(nt, 0.0), tri_sampled(nt, 0.0);
#pragma omp parallel for schedule(dynamic, 64)
  for (std::size_t tri = 0; tri < nt; ++tri) {
    const Vec3 p0 = point(tv, tt[3 * tri]), p1 = point(tv, tt[3 * tri + 1]), p2 = point(tv, tt[3 * tri + 2]);
    const Vec3 e1 = sub(p1, p0), e2 = sub(p2, p0);
    Vec3 nrm = cross(e1, e2);
    const double a2 = norm(nrm);
    if (a2 <= 0) continue;
    for (double& v : nrm) v /= a2;
    const int ns = r.subdivisions[tri];
    const double sub_area = 0.5 * a2 / (static_cast<double>(ns) * ns);
    double tri_cov = 0.0, tri_area = 0.0;
    std::int64_t sample = r.sample_offsets[tri] - 1;
    for (int i = 0; i < ns; ++i)
      for (int j = 0; i + j < ns; ++j)
        for (int up = 0; up < 2; ++up) {
          if (up == 1 && i + j + 1 >= ns) continue;
          ++sample;
          // Centroid of the sub-triangle, in barycentric grid units along e1 and e2.
          const double u = up ? (i + 2.0 / 3.0) : (i + 1.0 / 3.0);
          const double v = up ? (j + 2.0 / 3.0) : (j + 1.0 / 3.0);
          Vec3 s;
          for (int d = 0; d < 3; ++d) s[d] = p0[d] + (u * e1[d] + v * e2[d]) / ns;
          bool inside = true;
          for (const HalfSpace& h : region)
            if ((s[h.axis] - h.value) * h.side < -1e-9) inside = false;
          if (!inside) continue;
          tri_area += sub_area;
          const std::size_t cid = lin(cell_of(0, s[0]), cell_of(1, s[1]), cell_of(2, s[2]));
          bool hit = false;
          for (std::int64_t it = cell_start[cid]; it < cell_start[cid + 1] && !hit; ++it) {
            const auto& q = quad[items[it]];
            // The line s + lambda n against the face's two triangles (Moller-Trumbore).
            for (int half = 0; half < 2 && !hit; ++half) {
              const Vec3 a = point(x, q[0]), b = point(x, q[half ? 2 : 1]), cc = point(x, q[half ? 3 : 2]);
              const Vec3 ab = sub(b, a), ac = sub(cc, a);
              const Vec3 pv = cross(nrm, ac);
              const double det = dot(ab, pv);
              if (std::abs(det) < 1e-12 * (norm(ab) * norm(ac) + 1e-300)) continue;
              const Vec3 sa = sub(s, a);
              const double bu = dot(sa, pv) / det;
              if (bu < -1e-9 || bu > 1 + 1e-9) continue;
              const Vec3 qv = cross(sa, ab);
              const double bv = dot(nrm, qv) / det;
              if (bv < -1e-9 || bu + bv > 1 + 1e-9) continue;
              const double lambda = dot(ac, qv) / det;
              if (std::abs(lambda) <= tol) hit = true;
            }
          }
          if (hit) tri_cov += sub_area;
          r.sample_state[sample] = hit ? 1 : 0;
        }
    if (tri_area > 0) r.triangle_covered[tri] = tri_cov / tri_area;
    tri_covered[tri] = tri_cov;
    tri_sampled[tri] = tri_area;
  }
  double covered = 0.0, area = 0.0;
  for (std::size_t tri = 0; tri < nt; ++tri) {
    covered += tri_covered[tri];
    area += tri_sampled[tri];
  }
  r.covered_area = covered;
  r.area = area;
  r.fraction = area > 0 ? covered / area : NaN;
  return r;
}

// ------------------------------------------------------------------------------------------

bool RunContext::has_orthotropic() const {
  return std::find(material_types.begin(), material_types.end(), "orthotropic") != material_types.end();
}
bool RunContext::has_suspension() const {
  return std::find(material_types.begin(), material_types.end(), "suspension") != material_types.end();
}

RunContext make_run_context(const ResultsReader& r) {
  RunContext c;
  c.info = parse_case_info(r.attribute("resolved_case"));
  c.reference = r.mesh_nodes();
  c.hexahedra = r.mesh_hexahedra();
  c.material = r.mesh_int("material");
  c.layer = r.mesh_int("layer");
  c.material_names = r.material_names();
  // A damaged file can hold any numbers: the mesh is checked before anything indexes with it.
  const std::size_t n_nodes = c.reference.size() / 3;
  if (c.reference.size() % 3 != 0 || c.hexahedra.size() % 8 != 0)
    throw std::runtime_error(fmt::format("/mesh: {} coordinates and {} element node ids are not N x 3 and M x 8 (a damaged file)",
                                         c.reference.size(), c.hexahedra.size()));
  for (std::size_t i = 0; i < c.reference.size(); ++i)
    if (!std::isfinite(c.reference[i]))
      throw std::runtime_error(fmt::format("/mesh/nodes: node {} has a non-finite coordinate (a damaged file)", i / 3));
  for (std::size_t i = 0; i < c.hexahedra.size(); ++i)
    if (c.hexahedra[i] < 0 || static_cast<std::size_t>(c.hexahedra[i]) >= n_nodes)
      throw std::runtime_error(fmt::format("/mesh/hexahedra: element {} names node {}, the mesh has {} nodes (a damaged file)", i / 8,
                                           c.hexahedra[i], n_nodes));
  const std::size_t m = c.n_elements();
  if (c.material.size() != m) c.material.assign(m, 0);
  if (c.layer.size() != m) c.layer.assign(m, 0);
  for (std::size_t e = 0; e < m; ++e)
    if (c.material[e] < 0 || c.material[e] > 100000 || c.layer[e] < 0 || c.layer[e] > 100000)
      throw std::runtime_error(fmt::format("/mesh: element {} has material id {} and layer {} (a damaged file)", e, c.material[e], c.layer[e]));
  std::int32_t n_mat = 0;
  for (auto id : c.material) n_mat = std::max(n_mat, id + 1);
  c.material_names.resize(std::max<std::size_t>(c.material_names.size(), static_cast<std::size_t>(n_mat)));
  c.material_types.assign(c.material_names.size(), "");
  for (std::size_t i = 0; i < c.material_names.size(); ++i) {
    const auto it = c.info.materials.find(c.material_names[i]);
    c.material_types[i] = it == c.info.materials.end() ? "suspension" : it->second.type;
  }
  c.topo = build_topology(c.reference, c.hexahedra);
  c.warp_angle.assign(m, NaN);
  for (std::size_t e = 0; e < m; ++e) {
    if (c.material_types[c.material[e]] != "orthotropic") continue;
    const auto it = c.info.materials.find(c.material_names[c.material[e]]);
    double a = it == c.info.materials.end() ? 0.0 : it->second.angle;
    if (c.layer[e] >= 0 && static_cast<std::size_t>(c.layer[e]) < c.info.layers.size()) a += c.info.layers[c.layer[e]].angle;
    c.warp_angle[e] = a;
  }
  // Symmetry planes at the reference bounding box (a node set named "...max" at the largest
  // coordinate, any other at the smallest): the modelled part is on the charge's side.
  for (const SymmetryInfo& s : c.info.symmetry) {
    const bool at_max = s.nodes.size() >= 3 && s.nodes.compare(s.nodes.size() - 3, 3, "max") == 0;
    c.region.push_back({s.axis, at_max ? c.topo.bbox_max[s.axis] : c.topo.bbox_min[s.axis], at_max ? -1 : 1});
  }
  // Charges meshed with mesh.charge.symmetry add their symmetry planes x = 0, y = 0 themselves.
  const auto add_plane = [&](int axis) {
    if (std::none_of(c.region.begin(), c.region.end(), [&](const HalfSpace& h) { return h.axis == axis; }))
      c.region.push_back({axis, 0.0, 1});
  };
  if (c.info.charge_symmetry == "half" || c.info.charge_symmetry == "quarter") add_plane(1);
  if (c.info.charge_symmetry == "quarter") add_plane(0);
  c.tools = r.tool_names();
  for (const auto& t : c.tools) {
    c.tool_moving.push_back(r.tool_moving(t));
    c.tool_vertices.push_back(r.tool_vertices(t));
    c.tool_triangles.push_back(r.tool_triangles(t));
    const std::size_t nv = c.tool_vertices.back().size() / 3;
    for (const auto id : c.tool_triangles.back())
      if (id < 0 || static_cast<std::size_t>(id) >= nv)
        throw std::runtime_error(fmt::format("/tools/{}: a triangle names vertex {}, the tool has {} (a damaged file)", t, id, nv));
  }
  for (std::size_t k = 0; k < c.tools.size(); ++k)
    if (!c.tool_moving[k]) {
      c.lower_tool = static_cast<int>(k);
      break;
    }
  if (c.lower_tool < 0) {
    c.fill_note = c.tools.empty() ? "no rigid tools (platens are prescribed faces)" : "no fixed (lower) mold";
  } else {
    for (const ToolInfo& ti : c.info.tools)
      if (ti.name == c.tools[c.lower_tool] && ti.shape == "plane")
        c.fill_note = fmt::format("the lower mold '{}' is an infinite plane (its stored patch is only a drawing aid)", ti.name);
  }
  const auto names = r.history_names();
  const auto has = [&](const char* n) { return std::find(names.begin(), names.end(), n) != names.end(); };
  if (has("time")) c.history_time = r.history("time");
  if (has("gap")) c.history_gap = r.history("gap");
  return c;
}

double gap_at(const RunContext& c, double t) {
  const auto& ts = c.history_time;
  const auto& g = c.history_gap;
  if (g.empty() || ts.size() != g.size()) return NaN;
  return interp_linear(ts, g, t);
}

FrameData read_frame(const ResultsReader& r, const RunContext& c, int k, bool all_fields) {
  FrameData f;
  f.index = k;
  f.time = r.frame_time(k);
  f.gap = gap_at(c, f.time);
  const auto get = [&](const char* name, std::vector<double>& v) {
    if (r.has_frame_field(k, name)) v = r.frame_field(k, name);
  };
  get("positions", f.positions);
  get("orientation", f.orientation);
  get("contact_pressure", f.contact_pressure);
  get("tool_offsets", f.tool_offsets);
  if (all_fields) {
    get("velocities", f.velocities);
    get("stress", f.stress);
    get("pressure", f.pressure);
    get("jacobian", f.jacobian);
    get("viscosity", f.viscosity);
  }
  if (f.positions.size() != c.reference.size())
    throw std::runtime_error(fmt::format("frame {}: positions have {} values, the mesh {} nodes", k, f.positions.size(),
                                         c.n_nodes()));
  return f;
}

FrameMetrics frame_metrics(const RunContext& c, const FrameData& f) {
  FrameMetrics fm;
  if (f.orientation.size() == 6 * c.n_elements()) fm.fibre = principal_fibre(f.orientation);
  fm.thickness = column_thickness(c.topo, f.positions);
  fm.wrinkling = wrinkling(c.topo, f.positions, f.contact_pressure);
  fm.scaled_jacobian = scaled_jacobian(c.hexahedra, f.positions);
  if (c.has_orthotropic()) fm.shear_angle = wft_shear_angle(c.reference, c.hexahedra, f.positions, c.warp_angle);
  const auto fold = [](const std::vector<double>& v, double& lo, double& hi, bool absolute) {
    for (double x : v) {
      if (std::isnan(x)) continue;
      if (absolute) x = std::abs(x);
      lo = std::isnan(lo) ? x : std::min(lo, x);
      hi = std::isnan(hi) ? x : std::max(hi, x);
    }
  };
  fold(fm.thickness, fm.min_thickness, fm.max_thickness, false);
  double ignored = NaN;
  fold(fm.wrinkling, ignored, fm.max_wrinkling, false);
  ignored = NaN;
  fold(fm.scaled_jacobian, fm.min_quality, ignored, false);
  ignored = NaN;
  fold(fm.shear_angle, ignored, fm.max_shear, true);
  return fm;
}

namespace {

bool lower_is_plane(const RunContext& c) {
  if (c.lower_tool < 0) return false;
  for (const ToolInfo& ti : c.info.tools)
    if (ti.name == c.tools[c.lower_tool]) return ti.shape == "plane";
  return false;
}

/// The trim rectangle on the plane lower mold (its stored patch: vertex 0 is the plane's
/// point, the first triangle gives the normal), as a grid of triangles about 16 samples wide.
void plane_trim_patch(const RunContext& c, const std::vector<double>& trim, double spacing, std::vector<double>& v,
                      std::vector<std::int64_t>& tri) {
  const auto& pv = c.tool_vertices[c.lower_tool];
  const auto& pt = c.tool_triangles[c.lower_tool];
  const Vec3 p0 = point(pv, pt[0]), p1 = point(pv, pt[1]), p2 = point(pv, pt[2]);
  Vec3 n = cross(sub(p1, p0), sub(p2, p0));
  const Vec3 o = point(pv, 0);
  if (std::abs(n[2]) < 1e-9 * norm(n)) throw std::runtime_error("trim line: the plane lower mold is parallel to the press axis");
  const double cell = std::max(16.0 * spacing, 1e-6);
  const long nx = std::max(1L, static_cast<long>(std::ceil((trim[1] - trim[0]) / cell)));
  const long ny = std::max(1L, static_cast<long>(std::ceil((trim[3] - trim[2]) / cell)));
  for (long j = 0; j <= ny; ++j)
    for (long i = 0; i <= nx; ++i) {
      const double x = trim[0] + (trim[1] - trim[0]) * static_cast<double>(i) / nx;
      const double y = trim[2] + (trim[3] - trim[2]) * static_cast<double>(j) / ny;
      v.insert(v.end(), {x, y, o[2] - (n[0] * (x - o[0]) + n[1] * (y - o[1])) / n[2]});
    }
  const auto id = [&](long i, long j) { return static_cast<std::int64_t>(j * (nx + 1) + i); };
  for (long j = 0; j < ny; ++j)
    for (long i = 0; i < nx; ++i) tri.insert(tri.end(), {id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j), id(i + 1, j + 1), id(i, j + 1)});
}

}  // namespace

std::vector<double> trim_line(const RunContext& c, const Thresholds& t) {
  if (t.trim.size() == 4) return t.trim;
  if (c.info.tray && c.info.tray_length > 0 && c.info.tray_width > 0)
    return {-c.info.tray_length / 2, c.info.tray_length / 2, -c.info.tray_width / 2, c.info.tray_width / 2};
  if (c.lower_tool < 0 || lower_is_plane(c)) return {};
  const auto& v = c.tool_vertices[c.lower_tool];
  if (v.empty()) return {};
  std::vector<double> b{v[0], v[0], v[1], v[1]};
  for (std::size_t i = 0; i < v.size() / 3; ++i) {
    b[0] = std::min(b[0], v[3 * i]), b[1] = std::max(b[1], v[3 * i]);
    b[2] = std::min(b[2], v[3 * i + 1]), b[3] = std::max(b[3], v[3 * i + 1]);
  }
  return b;
}

FillResult frame_fill(const RunContext& c, const FrameData& f, const Thresholds& t) {
  if (c.lower_tool < 0) return {};
  const bool plane_trim = lower_is_plane(c) && t.trim.size() == 4;
  if (!c.fill_note.empty() && !plane_trim) return {};
  std::vector<double> v;
  std::vector<std::int64_t> tri;
  const double spacing = t.fill_spacing > 0 ? t.fill_spacing : c.topo.element_size;
  if (plane_trim) {
    plane_trim_patch(c, t.trim, spacing, v, tri);
  } else {
    v = c.tool_vertices[c.lower_tool];
    tri = c.tool_triangles[c.lower_tool];
  }
  if (f.tool_offsets.size() >= 3 * c.tools.size())
    for (std::size_t i = 0; i < v.size() / 3; ++i)
      for (int d = 0; d < 3; ++d) v[3 * i + d] += f.tool_offsets[3 * c.lower_tool + d];
  // Samples outside the trim line are not part of the part (as those outside the modelled
  // region of a symmetric model).
  std::vector<HalfSpace> region = c.region;
  if (t.trim.size() == 4)
    region.insert(region.end(), {{0, t.trim[0], 1}, {0, t.trim[1], -1}, {1, t.trim[2], 1}, {1, t.trim[3], -1}});
  FillResult r = mold_fill(c.topo, c.hexahedra, f.positions, v, tri, t.fill_tolerance * c.topo.initial_thickness,
                           region, spacing);
  r.triangles = std::move(tri);
  return r;
}

void accumulate(RunMetrics& m, const FrameData& f, const FrameMetrics& fm) {
  ++m.frames;
  m.final_time = f.time;
  if (!std::isnan(fm.max_shear) && !(fm.max_shear <= m.max_shear)) m.max_shear = fm.max_shear, m.max_shear_frame = f.index;
  m.final_max_shear = fm.max_shear;
  const double w = std::isnan(fm.max_wrinkling) ? 0.0 : fm.max_wrinkling;  // every column clamped: flat
  if (!(w <= m.wrinkling_max)) m.wrinkling_max = w, m.wrinkling_max_frame = f.index;
  m.wrinkling_final = w;
  if (!std::isnan(fm.min_quality) && !(fm.min_quality >= m.min_quality))
    m.min_quality = fm.min_quality, m.min_quality_frame = f.index;
  m.min_thickness = fm.min_thickness;
  m.max_thickness = fm.max_thickness;
}

void add_history_metrics(RunMetrics& m, const ResultsReader& r, const RunContext& c) {
  m.status = r.status();
  m.completed = m.status == k_status_completed;
  if (r.has_failure()) {
    const FailureInfo f = r.failure();
    m.failure = f.message;
    m.failure_kind = f.kind;
  } else if (!m.completed) {
    m.failure = r.attribute("status_message");
  }
  const auto names = r.history_names();
  const auto series = [&](const char* n) {
    return std::find(names.begin(), names.end(), n) == names.end() ? std::vector<double>{} : r.history(n);
  };
  const auto gap = series("gap"), force = series("press_force");
  m.has_press = !gap.empty();
  if (m.has_press) {
    m.initial_gap = gap.front();
    m.final_gap = gap.back();
    // The press's final gap: press.final_gap, else a tray's thickness; none when the case
    // ends on time (a prescribed-face press without final_gap).
    if (c.info.final_gap > 0) m.target_gap = c.info.final_gap;
    else if (c.info.tray && c.info.tray_thickness > 0) m.target_gap = c.info.tray_thickness;
  }
  for (double v : force) m.max_press_force = std::isnan(m.max_press_force) ? v : std::max(m.max_press_force, v);
  m.capacity = c.info.capacity;
  const auto added = series("added_mass_ratio"), err = series("energy_error"), wext = series("external_work"),
             vol = series("max_volume_error"), ke = series("kinetic_energy");
  if (!added.empty()) m.added_mass_ratio = added.back();
  if (!wext.empty()) m.external_work = wext.back();
  if (!err.empty() && !wext.empty()) m.energy_error = std::abs(err.back()) / std::max(std::abs(wext.back()), 1e-300);
  for (double v : vol) m.max_volume_error = std::isnan(m.max_volume_error) ? std::abs(v) : std::max(m.max_volume_error, std::abs(v));
  // Quasi-static check: the largest KE / W_ext once the work is 1 % of its final value.
  if (ke.size() == wext.size() && !wext.empty()) {
    const double w_end = std::abs(wext.back());
    for (std::size_t i = 0; i < ke.size(); ++i)
      if (std::abs(wext[i]) > 0.01 * w_end && w_end > 0) {
        const double q = ke[i] / std::abs(wext[i]);
        m.max_ke_ratio = std::isnan(m.max_ke_ratio) ? q : std::max(m.max_ke_ratio, q);
      }
  }
}

RunMetrics evaluate_run(const ResultsReader& r, const Thresholds& t) {
  const RunContext c = make_run_context(r);
  RunMetrics m;
  const int n = r.frame_count();
  FrameData last;
  FillResult fill;
  for (int k = 0; k < n; ++k) {
    FrameData f = read_frame(r, c, k, false);
    accumulate(m, f, frame_metrics(c, f));
    if (k == n - 1) {
      fill = frame_fill(c, f, t);
      last = std::move(f);
    }
  }
  m.fill = fill.fraction;
  m.fill_note = n == 0 ? "no frames written" : (std::isnan(fill.fraction) ? c.fill_note : "");
  add_history_metrics(m, r, c);
  if (n > 0) add_part_metrics(m, c, last, fill, t);
  return m;
}

double material_density(const RunContext& c, std::int32_t mat) {
  const auto it = c.info.materials.find(c.material_names[mat]);
  if (it != c.info.materials.end()) return used_density(it->second);
  MaterialInfo unknown;  // no resolved case: the solver's default for the type
  unknown.type = c.material_types[mat];
  return used_density(unknown);
}

void add_part_metrics(RunMetrics& m, const RunContext& c, const FrameData& last, const FillResult& fill,
                      const Thresholds& t) {
  const std::size_t ne = c.n_elements();
  m.symmetry_factor = std::pow(2.0, static_cast<double>(c.region.size()));
  const double sf = m.symmetry_factor;
  const int ax = c.topo.stack_axis;
  // Reference plan area: bottom-skin faces projected on the plane normal to the stack axis.
  double area = 0.0;
  for (std::size_t f = 0; f < c.topo.boundary_element.size(); ++f) {
    if (c.topo.boundary_skin[f] != -1) continue;
    const std::int64_t* h = &c.hexahedra[8 * c.topo.boundary_element[f]];
    const int* fv = HEX_FACES[c.topo.boundary_face[f]];
    const Vec3 a = point(c.reference, h[fv[0]]), b = point(c.reference, h[fv[1]]), cc = point(c.reference, h[fv[2]]),
               d = point(c.reference, h[fv[3]]);
    area += 0.5 * std::abs(cross(sub(cc, a), sub(d, b))[ax]);
  }
  m.charge_area = sf * area;
  // Volumes at the final frame: whole elements (2 x 2 x 2 Gauss points, exact for the
  // trilinear map) where the element lies inside or outside the trim line; where the trim line
  // crosses its plan bounding box, lines along xi cut exactly by the trim rectangle (below).
  const std::vector<double> trim = trim_line(c, t);
  m.trim = trim;
  /// Position and det J of the trilinear map of hex h at parametric point q.
  const auto map_point = [&](const std::int64_t* h, const double q[3], double x[3]) {
    Eigen::Matrix3d jac = Eigen::Matrix3d::Zero();
    x[0] = x[1] = x[2] = 0.0;
    for (int a = 0; a < 8; ++a) {
      double nv = 0.125;
      for (int d = 0; d < 3; ++d) nv *= 1 + HEX_SIGN[a][d] * q[d];
      for (int r = 0; r < 3; ++r) {
        const double xa = last.positions[3 * h[a] + r];
        x[r] += nv * xa;
        for (int d = 0; d < 3; ++d) {
          double dn = 0.125 * HEX_SIGN[a][d];
          for (int o = 0; o < 3; ++o)
            if (o != d) dn *= 1 + HEX_SIGN[a][o] * q[o];
          jac(r, d) += dn * xa;
        }
      }
    }
    return jac.determinant();
  };
  double v0 = 0.0, mass = 0.0, v_final = 0.0, v_out = 0.0, mass_out = 0.0;
  const double g = 1.0 / std::sqrt(3.0);
  for (std::size_t e = 0; e < ne; ++e) {
    const std::int64_t* h = &c.hexahedra[8 * e];
    const double rho = material_density(c, c.material[e]);
    const double ve0 = centroid_jacobian(c.reference, h).determinant() * 8.0;  // exact for the extruded (prismatic) reference
    v0 += ve0;
    mass += rho * ve0;
    double ve = 0.0, x[3];
    for (int a = 0; a < 8; ++a) {
      const double q[3] = {HEX_SIGN[a][0] * g, HEX_SIGN[a][1] * g, HEX_SIGN[a][2] * g};
      ve += map_point(h, q, x);
    }
    v_final += ve;
    if (trim.size() != 4) continue;
    double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
    for (int a = 0; a < 8; ++a)
      for (int d = 0; d < 2; ++d) lo[d] = std::min(lo[d], last.positions[3 * h[a] + d]), hi[d] = std::max(hi[d], last.positions[3 * h[a] + d]);
    double vo = 0.0;
    if (hi[0] < trim[0] || lo[0] > trim[1] || hi[1] < trim[2] || lo[1] > trim[3]) {
      vo = ve;
    } else if (!(lo[0] >= trim[0] && hi[0] <= trim[1] && lo[1] >= trim[2] && hi[1] <= trim[3])) {
      // Outside = the union of the half-planes x < xmin, x > xmax, y < ymin, y > ymax:
      // the sum of their volumes less the four corners (two half-planes at once). The
      // trilinear map is linear along each parametric line, so the part of a line in an
      // intersection of half-planes is one interval, found exactly, on which det J (a
      // quadratic along the line) is integrated exactly by 2-point Gauss. Each volume uses the
      // lines of the in-plane parametric direction most aligned with its bound's normal (x for
      // x bounds, y for y bounds), so the integrand is smooth across the lines: NP midpoints
      // across, 2 Gauss points through the thickness (optimize/README.md "Studies", "Metrics": 6e-5 against
      // converged sampling on a coarse charge).
      constexpr int NP = 64;
      const Eigen::Matrix3d jc = centroid_jacobian(last.positions, h);
      const auto along = [&](int d) {  // parametric direction (0 or 1) most aligned with axis d
        const double c0 = std::abs(jc(d, 0)) / std::max(jc.col(0).norm(), 1e-300);
        const double c1 = std::abs(jc(d, 1)) / std::max(jc.col(1).norm(), 1e-300);
        return c0 >= c1 ? 0 : 1;
      };
      struct HalfPlane {
        int axis;
        double bound;
        int side;  // +1: x[axis] > bound, -1: x[axis] < bound
      };
      const auto volume = [&](int dir, std::initializer_list<HalfPlane> planes, int np) {
        double v = 0.0;
        for (int j = 0; j < np; ++j)
          for (int k = 0; k < 2; ++k) {
            double q[3];
            q[1 - dir] = -1 + (2 * j + 1.0) / np;
            q[2] = k ? g : -g;
            double xm[3], xp[3];
            q[dir] = -1;
            map_point(h, q, xm);
            q[dir] = 1;
            map_point(h, q, xp);
            double a = -1, b = 1;
            for (const HalfPlane& hp : planes) {
              const double A = 0.5 * (xm[hp.axis] + xp[hp.axis]) - hp.bound, B = 0.5 * (xp[hp.axis] - xm[hp.axis]);
              // hp.side * (A + B s) > 0
              if (std::abs(B) < 1e-14 * (std::abs(A) + std::abs(hp.bound) + 1)) {
                if (hp.side * A <= 0) a = b;
                continue;
              }
              const double s0 = -A / B;
              if (hp.side * B > 0) a = std::max(a, s0);
              else b = std::min(b, s0);
            }
            if (!(a < b)) continue;
            const double mid = 0.5 * (a + b), half = 0.5 * (b - a);
            q[dir] = mid - half * g;
            double f = map_point(h, q, x);
            q[dir] = mid + half * g;
            f += map_point(h, q, x);
            v += half * f * (2.0 / np);
          }
        return v;
      };
      const HalfPlane xl{0, trim[0], -1}, xh{0, trim[1], 1}, yl{1, trim[2], -1}, yh{1, trim[3], 1};
      const int dx = along(0), dy = along(1);
      // A corner: along the lines of the bound that crosses the element (the other one is then
      // met or not by whole lines); when both cross, 8 times the lines.
      const auto corner = [&](const HalfPlane& a, const HalfPlane& b) {
        const bool cross_x = lo[0] < a.bound && a.bound < hi[0], cross_y = lo[1] < b.bound && b.bound < hi[1];
        if (!cross_x) return volume(dy, {a, b}, NP);
        if (!cross_y) return volume(dx, {a, b}, NP);
        return volume(dx, {a, b}, 8 * NP);
      };
      vo = volume(dx, {xl}, NP) + volume(dx, {xh}, NP) + volume(dy, {yl}, NP) + volume(dy, {yh}, NP) - corner(xl, yl) -
           corner(xl, yh) - corner(xh, yl) - corner(xh, yh);
    }
    v_out += vo;
    mass_out += ve > 0 ? rho * ve0 * vo / ve : 0.0;
  }
  m.charge_volume = sf * v0;
  m.charge_mass = sf * mass;
  if (trim.size() == 4) {
    m.overflow_volume = sf * v_out;
    m.overflow_fraction = v_final > 0 ? v_out / v_final : NaN;
    m.overflow_mass = sf * mass_out;
  }
  // Fill: unfilled area and edge-connected unfilled patches (triangles with an open sample).
  if (!std::isnan(fill.fraction)) {
    m.mold_area = sf * fill.area;
    m.unfilled_area = sf * (fill.area - fill.covered_area);
    const std::size_t nt = fill.triangle_covered.size();
    if (fill.triangles.size() == 3 * nt) {
      UnionFind uf(nt);
      std::map<std::pair<std::int64_t, std::int64_t>, std::int64_t> edge_owner;
      const auto open = [&](std::size_t k) { return !std::isnan(fill.triangle_covered[k]) && fill.triangle_covered[k] < 1.0 - 1e-9; };
      for (std::size_t k = 0; k < nt; ++k) {
        if (!open(k)) continue;
        for (int a = 0; a < 3; ++a) {
          std::int64_t p = fill.triangles[3 * k + a], q = fill.triangles[3 * k + (a + 1) % 3];
          if (p > q) std::swap(p, q);
          const auto [it, inserted] = edge_owner.emplace(std::make_pair(p, q), static_cast<std::int64_t>(k));
          if (!inserted) uf.unite(it->second, static_cast<std::int64_t>(k));
        }
      }
      int regions = 0;
      for (std::size_t k = 0; k < nt; ++k)
        if (open(k) && uf.find(static_cast<std::int64_t>(k)) == static_cast<std::int64_t>(k)) ++regions;
      m.unfilled_regions = regions;
    }
  }
  // Mean fibre alignment (largest eigenvalue of A), volume-weighted over suspension elements.
  if (last.orientation.size() == 6 * ne) {
    const PrincipalFibre pf = principal_fibre(last.orientation);
    std::vector<Vec3> centre(ne);
    std::vector<double> vol(ne);
    for (std::size_t e = 0; e < ne; ++e) {
      Vec3 x{0, 0, 0};
      for (int a = 0; a < 8; ++a)
        for (int d = 0; d < 3; ++d) x[d] += 0.125 * last.positions[3 * c.hexahedra[8 * e + a] + d];
      centre[e] = x;
      vol[e] = std::max(0.0, centroid_jacobian(last.positions, &c.hexahedra[8 * e]).determinant() * 8.0);
    }
    const auto mean_in = [&](const std::vector<double>* box) {
      double s = 0.0, w = 0.0;
      for (std::size_t e = 0; e < ne; ++e) {
        if (!c.is_suspension(e)) continue;
        if (box) {
          // The element or one of its mirror images (symmetry planes) inside the box.
          bool in = false;
          const std::size_t nm = std::size_t{1} << c.region.size();
          for (std::size_t mask = 0; mask < nm && !in; ++mask) {
            Vec3 x = centre[e];
            for (std::size_t r = 0; r < c.region.size(); ++r)
              if (mask & (std::size_t{1} << r)) x[c.region[r].axis] = 2 * c.region[r].value - x[c.region[r].axis];
            in = x[0] >= (*box)[0] && x[0] <= (*box)[1] && x[1] >= (*box)[2] && x[1] <= (*box)[3] &&
                 (box->size() < 6 || (x[2] >= (*box)[4] && x[2] <= (*box)[5]));
          }
          if (!in) continue;
        }
        s += vol[e] * pf.lambda1[e];
        w += vol[e];
      }
      return w > 0 ? s / w : NaN;
    };
    m.mean_alignment = mean_in(nullptr);
    for (const AlignmentRegion& r : t.regions) m.region_alignment.emplace_back(r.name, mean_in(&r.box));
  }
}

std::vector<NamedMetric> metric_list(const RunMetrics& m, const Thresholds& t) {
  const auto b = [](bool v) { return v ? 1.0 : 0.0; };
  std::vector<NamedMetric> l = {
      {"completed", "-", "1 when the run reached the end of the schedule, 0 when it stopped on an instability", b(m.completed)},
      {"feasible", "-", "1 when every applicable item of the feasibility verdict passes (judge())", b(judge(m, t).feasible)},
      {"fill", "-", "share of the lower mold covered by the charge at the final frame", m.fill},
      {"unfilled_area", "mm^2", "lower-mold area not covered at the final frame (whole part)", m.unfilled_area},
      {"unfilled_regions", "-", "edge-connected patches of lower-mold triangles with an open fill sample (modelled part)",
       m.unfilled_regions < 0 ? NaN : static_cast<double>(m.unfilled_regions)},
      {"mold_area", "mm^2", "sampled area of the lower mold (whole part)", m.mold_area},
      {"charge_area", "mm^2", "plan area of the charge before pressing (whole part)", m.charge_area},
      {"charge_volume", "mm^3", "charge volume before pressing (whole part)", m.charge_volume},
      {"charge_mass", "tonne", "charge mass (whole part)", m.charge_mass},
      {"overflow_volume", "mm^3", "charge volume outside the trim line at the final frame (whole part)", m.overflow_volume},
      {"overflow_fraction", "-", "share of the charge volume outside the trim line at the final frame", m.overflow_fraction},
      {"overflow_mass", "tonne", "charge mass outside the trim line at the final frame (whole part)", m.overflow_mass},
      {"max_press_force", "N", "largest press force over the run (modelled part, as /history/press_force)", m.max_press_force},
      {"final_gap", "mm", "mold gap at the end of the run", m.final_gap},
      {"max_shear", "deg", "largest WFT in-plane shear angle |gamma| over all frames", m.max_shear},
      {"final_max_shear", "deg", "largest WFT in-plane shear angle at the final frame", m.final_max_shear},
      {"wrinkling", "-", "wrinkling indicator at the final frame (laminate thicknesses)", m.wrinkling_final},
      {"wrinkling_max", "-", "wrinkling indicator, maximum over all frames", m.wrinkling_max},
      {"min_quality", "-", "smallest scaled Jacobian over all frames", m.min_quality},
      {"min_thickness", "mm", "smallest formed thickness at the final frame", m.min_thickness},
      {"max_thickness", "mm", "largest formed thickness at the final frame", m.max_thickness},
      {"alignment", "-", "mean largest eigenvalue of A over the LFT (volume-weighted, final frame): 0.5 planar random, 1 aligned", m.mean_alignment},
      {"added_mass_ratio", "-", "mass added by mass scaling / physical mass", m.added_mass_ratio},
      {"energy_error", "-", "|energy balance residual| / external work at the end", m.energy_error},
      {"max_volume_error", "-", "largest |J - 1| over the run", m.max_volume_error},
      {"max_ke_ratio", "-", "largest kinetic energy / external work (quasi-static check)", m.max_ke_ratio},
  };
  for (const AlignmentRegion& r : t.regions) {
    double v = NaN;
    for (const auto& [name, a] : m.region_alignment)
      if (name == r.name) v = a;
    l.push_back({"alignment." + r.name, "-", "mean largest eigenvalue of A in region '" + r.name + "' (final frame)", v});
  }
  return l;
}

std::vector<NamedMetric> metric_catalog(const Thresholds& t) {
  RunMetrics m;
  std::vector<NamedMetric> l = metric_list(m, t);
  for (auto& x : l) x.value = NaN;
  return l;
}

Feasibility judge(const RunMetrics& m, const Thresholds& t) {
  Feasibility out;
  const auto item = [&](std::string name, CheckStatus s, std::string value, std::string limit, std::string reason) {
    out.items.push_back({std::move(name), s, std::move(value), std::move(limit), std::move(reason)});
  };
  const auto pass = [](bool ok) { return ok ? CheckStatus::pass : CheckStatus::fail; };
  if (m.completed) {
    item("Run completed", CheckStatus::pass, "yes", "no instability", "the solver reached the end of the schedule");
  } else if ((m.status == k_status_failed || m.status == k_status_completed) && m.failure_kind != "io") {
    // A run that stopped on an instability (status "completed" with completed = false: a
    // RunMetrics filled by hand): the process is not feasible with these settings.
    item("Run completed", CheckStatus::fail, "no", "no instability", "the run stopped: " + m.failure);
  } else {
    // Killed, interrupted or a failed write: what the part would have become is unknown.
    out.determined = false;
    const std::string upto = std::isnan(m.final_time) ? std::string() : fmt::format("; the frames reach t = {:.4g} s", m.final_time);
    if (m.status == k_status_running)
      item("Run completed", CheckStatus::fail, "incomplete", "the run's end recorded",
           "results.h5 still says \"running\": the run was killed or is still going" + upto);
    else if (m.status == k_status_interrupted)
      item("Run completed", CheckStatus::fail, "interrupted", "the run's end recorded",
           (m.failure.empty() ? std::string("the run was interrupted") : m.failure) + upto);
    else
      item("Run completed", CheckStatus::fail, m.status, "the run's end recorded",
           (m.failure.empty() ? "status \"" + m.status + "\"" : m.failure) + upto);
  }
  if (m.has_press && !std::isnan(m.target_gap)) {
    const double tol = t.gap_tolerance + 1e-3 * std::abs(m.initial_gap - m.target_gap);
    const bool ok = m.final_gap <= m.target_gap + tol;
    item("Mold closed", pass(ok), fmt::format("{:.4g} mm", m.final_gap), fmt::format("<= {:.4g} mm", m.target_gap + tol),
         ok ? "the press reached the final gap" : fmt::format("the press stopped {:.3g} mm short of the final gap", m.final_gap - m.target_gap));
  } else {
    item("Mold closed", CheckStatus::not_applicable, m.has_press ? fmt::format("{:.4g} mm", m.final_gap) : "-", "-",
         m.has_press ? "the case sets no press.final_gap (the run ends on time)" : "no press");
  }
  if (!std::isnan(m.fill)) {
    const bool ok = m.fill >= t.fill_required;
    item("Full fill", pass(ok), fmt::format("{:.2f} %", 100 * m.fill), fmt::format(">= {:.3g} %", 100 * t.fill_required),
         ok ? "the charge covers the lower mold at the final frame"
            : fmt::format("{:.2f} % of the lower mold is not covered at the final frame", 100 * (1 - m.fill)));
  } else {
    item("Full fill", CheckStatus::not_applicable, "-", fmt::format(">= {:.3g} %", 100 * t.fill_required),
         m.fill_note.empty() ? "not evaluated" : m.fill_note);
  }
  const double cap = t.press_capacity > 0 ? t.press_capacity : m.capacity;
  if (std::isnan(m.max_press_force)) {
    item("Press force", CheckStatus::not_applicable, "-", "-", "no press force recorded");
  } else if (cap <= 0) {
    item("Press force", CheckStatus::not_applicable, fmt::format("{:.4g} N", m.max_press_force), "-",
         "no press capacity: press.capacity = 0 in the case (set it, or --press-capacity)");
  } else {
    // The capacity is the press's: compared with the whole part's force (a half or quarter
    // model carries 1/2 or 1/4 of it), as the solver's press control does.
    const double whole = m.max_press_force * m.symmetry_factor;
    const bool ok = whole <= cap * (1 + t.press_force_allowance);
    const std::string part = m.symmetry_factor > 1.0 ? fmt::format(" (whole part: {:g} x the model's)", m.symmetry_factor) : "";
    item("Press force", pass(ok), fmt::format("{:.4g} N", whole),
         fmt::format("<= {:.4g} N ({} capacity + {:.3g} %)", cap * (1 + t.press_force_allowance),
                     t.press_capacity > 0 ? "given" : "case", 100 * t.press_force_allowance),
         (ok ? fmt::format("{:.1f} % of the capacity", 100 * whole / cap)
             : fmt::format("the force exceeds the capacity by {:.1f} %", 100 * (whole / cap - 1))) + part);
  }
  if (std::isnan(m.max_shear)) {
    item("WFT shear angle", CheckStatus::not_applicable, "-", fmt::format("<= {:.3g} deg", t.locking_angle),
         m.frames == 0 ? "no frames written" : "no woven (orthotropic) layer");
  } else {
    const bool ok = m.max_shear <= t.locking_angle;
    item("WFT shear angle", pass(ok), fmt::format("{:.3g} deg", m.max_shear), fmt::format("<= {:.3g} deg (locking)", t.locking_angle),
         fmt::format("largest in-plane shear over all frames (frame {}){}", m.max_shear_frame,
                     ok ? "" : ": the fabric locks and wrinkles"));
  }
  if (m.frames == 0) {
    item("Wrinkling", CheckStatus::not_applicable, "-", "-", "no frames written");
    item("Element quality", CheckStatus::not_applicable, "-", "-", "no frames written");
  } else {
    const bool ok = m.wrinkling_final <= t.wrinkling_limit;
    item("Wrinkling", pass(ok), fmt::format("{:.3g}", m.wrinkling_final), fmt::format("<= {:.3g}", t.wrinkling_limit),
         fmt::format("largest kink at the final frame, in laminate thicknesses (over all frames {:.3g}, frame {})",
                     m.wrinkling_max, m.wrinkling_max_frame));
    const bool q = m.min_quality >= t.min_scaled_jacobian;
    item("Element quality", pass(q), fmt::format("{:.3g}", m.min_quality), fmt::format(">= {:.3g}", t.min_scaled_jacobian),
         fmt::format("smallest scaled Jacobian over all frames (frame {})", m.min_quality_frame));
  }
  out.feasible = out.determined &&
                 std::none_of(out.items.begin(), out.items.end(), [](const VerdictItem& i) { return i.status == CheckStatus::fail; });
  return out;
}

}  // namespace lamiflow::reports
