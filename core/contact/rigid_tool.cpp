#include "core/contact/rigid_tool.hpp"

#include <algorithm>
#include <chrono>
#include <cctype>
#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

namespace lamiflow {
namespace {

using V3 = std::array<double, 3>;
inline V3 sub(const V3& a, const V3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline V3 cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double norm(const V3& a) { return std::sqrt(dot(a, a)); }

/// Closest point on triangle (a, b, c) to p (Ericson, Real-Time Collision Detection, 5.1.5).
V3 closest_on_triangle(const V3& p, const V3& a, const V3& b, const V3& c) {
  const V3 ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  const double d1 = dot(ab, ap), d2 = dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const V3 bp = sub(p, b);
  const double d3 = dot(ab, bp), d4 = dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {a[0] + v * ab[0], a[1] + v * ab[1], a[2] + v * ab[2]};
  }
  const V3 cp = sub(p, c);
  const double d5 = dot(ab, cp), d6 = dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {a[0] + w * ac[0], a[1] + w * ac[1], a[2] + w * ac[2]};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b[0] + w * (c[0] - b[0]), b[1] + w * (c[1] - b[1]), b[2] + w * (c[2] - b[2])};
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return {a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w};
}

}  // namespace

/// Uniform grid of triangle lists: each cell lists the triangles within `band` of it, so the
/// closest triangle of any point within `band` of the surface is in its cell's list.
struct ToolGeometry::Grid {
  V3 lo{};
  double h = 1.0;
  int n[3] = {1, 1, 1};
  std::vector<std::int32_t> start;  ///< CSR offsets per cell
  std::vector<std::int32_t> tri;    ///< triangle ids
  std::vector<V3> face_normal;
  std::vector<V3> centre;           ///< bounding-sphere centre (vertex mean) per triangle
  std::vector<double> radius;       ///< bounding-sphere radius per triangle
  long cell(int i, int j, int k) const { return (static_cast<long>(k) * n[1] + j) * n[0] + i; }
};

ToolGeometry::ToolGeometry(const ToolSpec& spec, double band) : m_spec(spec), m_band(band) {
  const double nn = norm(m_spec.normal);
  if (m_spec.shape != ToolShape::mesh) {
    if (!(nn > 0.0)) throw std::invalid_argument(fmt::format("tool '{}': normal must be non-zero", spec.name));
    for (double& c : m_spec.normal) c /= nn;
    if (m_spec.shape == ToolShape::disk && !(m_spec.radius > 0.0))
      throw std::invalid_argument(fmt::format("tool '{}': disk radius = {} must be > 0", spec.name, spec.radius));
    return;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const TriangleSurface& s = m_spec.surface;
  if (s.triangles.empty()) throw std::invalid_argument(fmt::format("tool '{}': the surface has no triangles", spec.name));
  auto g = std::make_unique<Grid>();
  V3 lo{1e300, 1e300, 1e300}, hi{-1e300, -1e300, -1e300};
  double edge = 0.0;
  for (const auto& t : s.triangles) {
    for (int a = 0; a < 3; ++a)
      for (int d = 0; d < 3; ++d) {
        lo[d] = std::min(lo[d], s.vertices[t[a]][d]);
        hi[d] = std::max(hi[d], s.vertices[t[a]][d]);
      }
    edge += norm(sub(s.vertices[t[1]], s.vertices[t[0]]));
    const V3 fn = cross(sub(s.vertices[t[1]], s.vertices[t[0]]), sub(s.vertices[t[2]], s.vertices[t[0]]));
    const double l = norm(fn);
    g->face_normal.push_back(l > 0 ? V3{fn[0] / l, fn[1] / l, fn[2] / l} : V3{0, 0, 1});
    V3 c{};
    for (int a = 0; a < 3; ++a)
      for (int d = 0; d < 3; ++d) c[d] += s.vertices[t[a]][d] / 3.0;
    double r = 0.0;
    for (int a = 0; a < 3; ++a) r = std::max(r, norm(sub(s.vertices[t[a]], c)));
    g->centre.push_back(c);
    g->radius.push_back(r * (1.0 + 1e-12));
  }
  edge /= static_cast<double>(s.triangles.size());
  // Cells of a third of a triangle: a cell then lists about the triangles whose band-expanded
  // boxes overlap it (~4 on a flat region), not the ~10 of cells of one triangle size (the
  // search is the dominant cost of contact with the tray molds).
  g->h = std::max({edge / 3.0, 0.5 * band, 1e-6});
  for (int d = 0; d < 3; ++d) {
    g->lo[d] = lo[d] - band - g->h;
    g->n[d] = std::max(1, static_cast<int>(std::ceil((hi[d] + band + g->h - g->lo[d]) / g->h)));
  }
  const long ncell = static_cast<long>(g->n[0]) * g->n[1] * g->n[2];
  if (ncell > 200'000'000L)
    throw std::invalid_argument(fmt::format("tool '{}': search grid of {} cells is too large (triangles too small for the tool size)", spec.name, ncell));
  // CSR lists in two passes over the triangles (count, then fill): no (cell, triangle) pair
  // list to sort, whose size (tens of millions with finely resolved fillets) dominated the
  // set-up time and memory. Each cell lists its triangles in increasing order, as a sort would.
  // Calls f(cell) for every cell within `band` of triangle ti's bounding box.
  const auto for_cells_of = [&](std::size_t ti, auto&& f) {
    const auto& t = s.triangles[ti];
    int c0[3], c1[3];
    for (int d = 0; d < 3; ++d) {
      double a = 1e300, b = -1e300;
      for (int k = 0; k < 3; ++k) {
        a = std::min(a, s.vertices[t[k]][d]);
        b = std::max(b, s.vertices[t[k]][d]);
      }
      c0[d] = std::clamp(static_cast<int>(std::floor((a - band - g->lo[d]) / g->h)), 0, g->n[d] - 1);
      c1[d] = std::clamp(static_cast<int>(std::floor((b + band - g->lo[d]) / g->h)), 0, g->n[d] - 1);
    }
    for (int k = c0[2]; k <= c1[2]; ++k)
      for (int j = c0[1]; j <= c1[1]; ++j)
        for (int i = c0[0]; i <= c1[0]; ++i) f(g->cell(i, j, k));
  };
  g->start.assign(ncell + 1, 0);
  std::int64_t total = 0;
  for (std::size_t ti = 0; ti < s.triangles.size(); ++ti)
    for_cells_of(ti, [&](long c) {
      ++g->start[c + 1];
      ++total;
    });
  if (total > std::numeric_limits<std::int32_t>::max())
    throw std::invalid_argument(fmt::format("tool '{}': search grid lists {} triangle entries, too many (triangles too small for the tool size)", spec.name, total));
  for (long c = 0; c < ncell; ++c) g->start[c + 1] += g->start[c];
  g->tri.resize(static_cast<std::size_t>(total));
  // Fill with start[c] as the cursor of cell c, then shift the offsets back by one cell.
  for (std::size_t ti = 0; ti < s.triangles.size(); ++ti)
    for_cells_of(ti, [&](long c) { g->tri[static_cast<std::size_t>(g->start[c]++)] = static_cast<std::int32_t>(ti); });
  for (long c = ncell; c > 0; --c) g->start[c] = g->start[c - 1];
  g->start[0] = 0;
  m_grid = std::move(g);
  m_build_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

ToolGeometry::~ToolGeometry() = default;
ToolGeometry::ToolGeometry(ToolGeometry&&) noexcept = default;
ToolGeometry& ToolGeometry::operator=(ToolGeometry&&) noexcept = default;

double ToolGeometry::signed_distance(const double p[3], double n[3], std::int32_t* hint) const {
  const auto& sp = m_spec;
  if (sp.shape != ToolShape::mesh) {
    const V3 r{p[0] - sp.point[0], p[1] - sp.point[1], p[2] - sp.point[2]};
    const double d = dot(r, sp.normal);
    if (sp.shape == ToolShape::disk) {
      const V3 t{r[0] - d * sp.normal[0], r[1] - d * sp.normal[1], r[2] - d * sp.normal[2]};
      if (dot(t, t) > sp.radius * sp.radius) return std::numeric_limits<double>::infinity();
    }
    n[0] = sp.normal[0];
    n[1] = sp.normal[1];
    n[2] = sp.normal[2];
    return d;
  }
  const Grid& g = *m_grid;
  int c[3];
  for (int d = 0; d < 3; ++d) {
    c[d] = static_cast<int>(std::floor((p[d] - g.lo[d]) / g.h));
    if (c[d] < 0 || c[d] >= g.n[d]) return std::numeric_limits<double>::infinity();
  }
  const long cell = g.cell(c[0], c[1], c[2]);
  const V3 P{p[0], p[1], p[2]};
  // The sign comes from the angle-weighted pseudo-normal of the closest feature (Baerentzen and
  // Aanaes 2005): at an edge or a vertex several triangles share the closest point, and the
  // normal of any single one of them can give the wrong side (at a convex edge whose face
  // normals are more than 90 degrees apart, a point outside lies behind one of the faces).
  // Triangles whose closest point coincides with the best one (within round-off) add their
  // normal weighted by their angle at that point (pi on an edge or inside a face).
  const double tie2 = (1e-9 * g.h) * (1e-9 * g.h);
  double best = std::numeric_limits<double>::infinity();
  V3 bc{}, pn{};
  std::int32_t best_tri = -1;
  const auto visit = [&](std::int32_t ti) {
    const auto& t = sp.surface.triangles[ti];
    const V3& a = sp.surface.vertices[t[0]];
    const V3& b = sp.surface.vertices[t[1]];
    const V3& cc = sp.surface.vertices[t[2]];
    const V3 q = closest_on_triangle(P, a, b, cc);
    const V3 dv = sub(P, q);
    const double d2 = dot(dv, dv);
    const bool tie = std::isfinite(best) && dot(sub(q, bc), sub(q, bc)) <= tie2;
    if (!(d2 < best) && !tie) return;
    double w = M_PI;
    const V3* corner[3] = {&a, &b, &cc};
    for (int m = 0; m < 3; ++m) {
      const V3 dq = sub(q, *corner[m]);
      if (dot(dq, dq) <= tie2) {
        const V3 e1 = sub(*corner[(m + 1) % 3], *corner[m]), e2 = sub(*corner[(m + 2) % 3], *corner[m]);
        w = std::acos(std::clamp(dot(e1, e2) / (norm(e1) * norm(e2)), -1.0, 1.0));
        break;
      }
    }
    const V3& fn = g.face_normal[ti];
    if (tie) {
      for (int d = 0; d < 3; ++d) pn[d] += w * fn[d];
      best = std::min(best, d2);
    } else {
      best = d2;
      bc = q;
      best_tri = ti;
      pn = {w * fn[0], w * fn[1], w * fn[2]};
    }
  };
  const std::int32_t first = hint ? *hint : -1;
  if (first >= 0 && static_cast<std::size_t>(first) < g.radius.size()) visit(first);
  // A node in contact (within a hundredth of a cell of the hinted triangle, its closest point
  // inside the face at least 10 distances r from every edge) needs no scan: any other part of
  // the surface within r of it would have to pass within r of the face's interior; a
  // neighbouring face folded back at an interior angle above 11.5 degrees stays farther
  // (|d cos b - e sin b| >= d for e >= 10 d), and separate sheets of one tool that close
  // together do not occur in molds. Most nodes pressed against a mold take this path.
  bool settled = false;
  if (best_tri >= 0 && best_tri == first && best <= (1e-2 * g.h) * (1e-2 * g.h)) {
    const auto& t = sp.surface.triangles[first];
    const V3& fn = g.face_normal[first];
    const double need = 10.0 * std::sqrt(best);
    settled = true;
    for (int m = 0; m < 3 && settled; ++m) {
      const V3& u = sp.surface.vertices[t[m]];
      const V3& v = sp.surface.vertices[t[(m + 1) % 3]];
      const V3 e = sub(v, u);
      const double margin = dot(cross(e, sub(bc, u)), fn) / norm(e);  // > 0 inside (counter-clockwise)
      settled = margin >= need;
    }
  }
  for (std::int32_t k = settled ? g.start[cell + 1] : g.start[cell]; k < g.start[cell + 1]; ++k) {
    const std::int32_t ti = g.tri[k];
    if (ti == first) continue;
    // Bounding sphere: the triangle is no closer than |P - centre| - radius.
    if (best < std::numeric_limits<double>::infinity()) {
      const V3 dc = sub(P, g.centre[ti]);
      const double reach = std::sqrt(best) + g.radius[ti];
      if (dot(dc, dc) > reach * reach) continue;
    }
    visit(ti);
  }
  if (hint) *hint = best_tri;
  if (!std::isfinite(best) || best > m_band * m_band) return std::numeric_limits<double>::infinity();
  const V3 dv = sub(P, bc);
  const double dist = std::sqrt(best);
  const double sgn = dot(dv, pn) >= 0.0 ? 1.0 : -1.0;
  if (dist > 1e-9 * g.h) {
    // Direction to the closest point: the true normal of the distance field (also at edges).
    for (int d = 0; d < 3; ++d) n[d] = sgn * dv[d] / dist;
  } else {
    // On the surface: the pseudo-normal (a zero-angle fold has none: then the first face's).
    const double l = norm(pn);
    const V3 fn = l > 0.0 ? V3{pn[0] / l, pn[1] / l, pn[2] / l} : g.face_normal[best_tri];
    for (int d = 0; d < 3; ++d) n[d] = fn[d];
  }
  return sgn * dist;
}

TriangleSurface read_stl(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::invalid_argument(fmt::format("{}: cannot open the STL file", path));
  std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  TriangleSurface s;
  std::map<std::array<double, 3>, std::int32_t> index;
  const auto vertex = [&](const std::array<double, 3>& v) {
    auto it = index.find(v);
    if (it != index.end()) return it->second;
    const auto id = static_cast<std::int32_t>(s.vertices.size());
    s.vertices.push_back(v);
    index.emplace(v, id);
    return id;
  };
  const bool binary = data.size() >= 84 && [&] {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    return data.size() == 84 + 50 * static_cast<std::size_t>(n);
  }();
  // ASCII STL starts with "solid"; anything else is binary, whose size the triangle count fixes.
  std::size_t first = 0;
  while (first < data.size() && std::isspace(static_cast<unsigned char>(data[first]))) ++first;
  const bool ascii = data.compare(first, 5, "solid") == 0 && data.find('\0') == std::string::npos;
  if (!binary && !ascii) {
    std::uint32_t n = 0;
    if (data.size() >= 84) std::memcpy(&n, data.data() + 80, 4);
    throw std::invalid_argument(
        data.size() >= 84
            ? fmt::format("{}: not a valid STL file: as binary STL its header announces {} triangles ({} bytes), the file has {} bytes "
                          "(cut short or damaged), and it does not start with \"solid\" (ASCII STL)",
                          path, n, 84 + 50 * static_cast<std::uint64_t>(n), data.size())
            : fmt::format("{}: not a valid STL file: {} bytes, shorter than a binary STL header (84), and it does not start with "
                          "\"solid\" (ASCII STL)",
                          path, data.size()));
  }
  const auto finite_vertex = [&](const std::array<double, 3>& v, std::size_t tri) {
    if (!std::isfinite(v[0]) || !std::isfinite(v[1]) || !std::isfinite(v[2]))
      throw std::invalid_argument(fmt::format("{}: triangle {} has a non-finite vertex ({}, {}, {}) (a damaged file)", path, tri, v[0], v[1], v[2]));
  };
  if (binary) {
    std::uint32_t n = 0;
    std::memcpy(&n, data.data() + 80, 4);
    for (std::uint32_t t = 0; t < n; ++t) {
      const char* rec = data.data() + 84 + 50 * t + 12;
      std::array<std::int32_t, 3> tri{};
      for (int a = 0; a < 3; ++a) {
        float f[3];
        std::memcpy(f, rec + 12 * a, 12);
        finite_vertex({f[0], f[1], f[2]}, t);
        tri[a] = vertex({f[0], f[1], f[2]});
      }
      s.triangles.push_back(tri);
    }
    return s;
  }
  std::istringstream is(data);
  std::string word;
  std::array<std::int32_t, 3> tri{};
  int k = 0;
  long line_vertices = 0;
  bool end = false;
  while (is >> word) {
    if (word == "endsolid") end = true;
    if (word == "vertex") {
      std::array<double, 3> v{};
      if (!(is >> v[0] >> v[1] >> v[2]))
        throw std::invalid_argument(fmt::format("{}: malformed vertex after {} vertices (not three numbers)", path, line_vertices));
      finite_vertex(v, s.triangles.size());
      ++line_vertices;
      tri[k++] = vertex(v);
      if (k == 3) {
        s.triangles.push_back(tri);
        k = 0;
      }
    }
  }
  if (s.triangles.empty()) throw std::invalid_argument(fmt::format("{}: no triangles found (neither ASCII nor binary STL)", path));
  if (k != 0 || !end)
    throw std::invalid_argument(fmt::format("{}: the ASCII STL ends {} after {} triangles (no \"endsolid\"): it looks cut short", path,
                                            k != 0 ? "inside a facet" : "without \"endsolid\"", s.triangles.size()));
  return s;
}

void write_stl(const TriangleSurface& s, const std::string& path) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw std::invalid_argument(fmt::format("{}: cannot write the STL file", path));
  char header[80] = "lamiflow tool surface";
  out.write(header, 80);
  const auto n = static_cast<std::uint32_t>(s.triangles.size());
  out.write(reinterpret_cast<const char*>(&n), 4);
  for (const auto& t : s.triangles) {
    const V3& a = s.vertices[t[0]];
    const V3& b = s.vertices[t[1]];
    const V3& c = s.vertices[t[2]];
    V3 nrm = cross(sub(b, a), sub(c, a));
    const double l = norm(nrm);
    if (l > 0) for (double& x : nrm) x /= l;
    float f[12];
    for (int d = 0; d < 3; ++d) {
      f[d] = static_cast<float>(nrm[d]);
      f[3 + d] = static_cast<float>(a[d]);
      f[6 + d] = static_cast<float>(b[d]);
      f[9 + d] = static_cast<float>(c[d]);
    }
    out.write(reinterpret_cast<const char*>(f), 48);
    const std::uint16_t attr = 0;
    out.write(reinterpret_cast<const char*>(&attr), 2);
  }
}

void validate_surface(const std::string& tool, const TriangleSurface& s) {
  std::map<std::pair<std::int32_t, std::int32_t>, std::vector<std::pair<std::size_t, int>>> edges;  // undirected -> (tri, dir)
  for (std::size_t t = 0; t < s.triangles.size(); ++t) {
    const auto& tr = s.triangles[t];
    const V3 fn = cross(sub(s.vertices[tr[1]], s.vertices[tr[0]]), sub(s.vertices[tr[2]], s.vertices[tr[0]]));
    if (!(norm(fn) > 0.0)) {
      const auto& v = s.vertices[tr[0]];
      throw std::invalid_argument(fmt::format("tool '{}': triangle {} at ({:.4g}, {:.4g}, {:.4g}) is degenerate (zero area)",
                                              tool, t, v[0], v[1], v[2]));
    }
    for (int a = 0; a < 3; ++a) {
      const std::int32_t i = tr[a], j = tr[(a + 1) % 3];
      edges[{std::min(i, j), std::max(i, j)}].emplace_back(t, i < j ? 1 : -1);
    }
  }
  std::map<std::int32_t, std::vector<std::int32_t>> boundary;  // boundary edge graph
  for (const auto& [e, uses] : edges) {
    const auto& v = s.vertices[e.first];
    if (uses.size() > 2)
      throw std::invalid_argument(fmt::format("tool '{}': edge at ({:.4g}, {:.4g}, {:.4g}) is shared by {} triangles (non-manifold)",
                                              tool, v[0], v[1], v[2], uses.size()));
    if (uses.size() == 2 && uses[0].second == uses[1].second)
      throw std::invalid_argument(fmt::format(
          "tool '{}': triangles {} and {} next to ({:.4g}, {:.4g}, {:.4g}) have inconsistent normals (one is flipped)", tool,
          uses[0].first, uses[1].first, v[0], v[1], v[2]));
    if (uses.size() == 1) {
      boundary[e.first].push_back(e.second);
      boundary[e.second].push_back(e.first);
    }
  }
  // Boundary loops: an open mold surface has one (its rim); any further loop is a hole.
  std::map<std::int32_t, bool> seen;
  std::vector<std::pair<double, V3>> loops;  // (length, centroid)
  for (const auto& [start, nb] : boundary) {
    if (seen[start]) continue;
    std::vector<std::int32_t> stack{start};
    double length = 0.0;
    V3 c{0, 0, 0};
    int count = 0;
    while (!stack.empty()) {
      const std::int32_t v = stack.back();
      stack.pop_back();
      if (seen[v]) continue;
      seen[v] = true;
      for (int d = 0; d < 3; ++d) c[d] += s.vertices[v][d];
      ++count;
      for (std::int32_t w : boundary[v]) {
        length += 0.5 * norm(sub(s.vertices[v], s.vertices[w]));
        if (!seen[w]) stack.push_back(w);
      }
    }
    for (double& x : c) x /= count;
    loops.emplace_back(length, c);
  }
  if (loops.size() > 1) {
    std::sort(loops.begin(), loops.end(), [](auto& a, auto& b) { return a.first > b.first; });
    const V3& c = loops[1].second;
    throw std::invalid_argument(fmt::format(
        "tool '{}': the surface has a hole (a boundary loop of {:.4g} mm) around ({:.4g}, {:.4g}, {:.4g}); close it in the CAD/mesh",
        tool, loops[1].first, c[0], c[1], c[2]));
  }
}

}  // namespace lamiflow
