/// \file structural_map.cpp
/// `lamiflow map`: sampling, point location in the formed part, averaging, cards, the deck and
/// the quality (structural_map.hpp).
#include "reports/structural_map.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>

#include "core/materials/orientation/orientation.hpp"
#include "reports/file_io.hpp"

namespace lamiflow::reports {
namespace {

using geometry::TargetMesh;
using geometry::TargetShape;
using Vec3 = std::array<double, 3>;

Vec3 sub(const Vec3& a, const Vec3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Vec3 cross(const Vec3& a, const Vec3& b) { return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]}; }
double dot(const Vec3& a, const Vec3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
double norm(const Vec3& a) { return std::sqrt(dot(a, a)); }
Vec3 unit(const Vec3& a) {
  const double n = norm(a);
  return n > 0 ? Vec3{a[0] / n, a[1] / n, a[2] / n} : Vec3{0, 0, 0};
}

/// Gauss-Legendre points and weights on [-1, 1] (Newton on P_n from Chebyshev guesses;
/// Press et al., Numerical Recipes, 3rd ed., 4.6.1 gauleg).
void gauss_legendre(int n, std::vector<double>& x, std::vector<double>& w) {
  x.assign(n, 0.0);
  w.assign(n, 0.0);
  for (int i = 0; i < (n + 1) / 2; ++i) {
    double z = std::cos(M_PI * (i + 0.75) / (n + 0.5)), pp = 0;
    for (int it = 0; it < 100; ++it) {
      double p1 = 1, p2 = 0;
      for (int j = 0; j < n; ++j) {
        const double p3 = p2;
        p2 = p1;
        p1 = ((2.0 * j + 1.0) * z * p2 - j * p3) / (j + 1);
      }
      pp = n * (z * p1 - p2) / (z * z - 1.0);
      const double z1 = z;
      z = z1 - p1 / pp;
      if (std::abs(z - z1) < 1e-15) break;
    }
    x[i] = -z, x[n - 1 - i] = z;
    w[i] = w[n - 1 - i] = 2.0 / ((1.0 - z * z) * pp * pp);
  }
}

/// VTK/Abaqus hexahedron corner signs of (xi, eta, zeta).
constexpr int HEX_S[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1}, {-1, -1, 1}, {1, -1, 1}, {1, 1, 1}, {-1, 1, 1}};

/// Trilinear map of a hexahedron (corners X, 8 x 3) at xi: position and Jacobian dx/dxi.
void hex_map(const double (&X)[8][3], const double xi[3], Vec3& x, double J[3][3]) {
  x = {0, 0, 0};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) J[r][c] = 0;
  for (int a = 0; a < 8; ++a) {
    const double f[3] = {1 + HEX_S[a][0] * xi[0], 1 + HEX_S[a][1] * xi[1], 1 + HEX_S[a][2] * xi[2]};
    const double N = 0.125 * f[0] * f[1] * f[2];
    const double dN[3] = {0.125 * HEX_S[a][0] * f[1] * f[2], 0.125 * HEX_S[a][1] * f[0] * f[2], 0.125 * HEX_S[a][2] * f[0] * f[1]};
    for (int r = 0; r < 3; ++r) {
      x[r] += N * X[a][r];
      for (int c = 0; c < 3; ++c) J[r][c] += dN[c] * X[a][r];
    }
  }
}

double det3(const double J[3][3]) {
  return J[0][0] * (J[1][1] * J[2][2] - J[1][2] * J[2][1]) - J[0][1] * (J[1][0] * J[2][2] - J[1][2] * J[2][0]) +
         J[0][2] * (J[1][0] * J[2][1] - J[1][1] * J[2][0]);
}

/// Finds the molding element that contains a point: a uniform grid of cells over the frame's
/// bounding box, each listing the elements whose bounding box meets it; then Newton's method
/// on the trilinear map from the centroid, accepted when it converges with |xi_i| <= 1 + 1e-9.
class Locator {
 public:
  explicit Locator(const FormedPart& p) : m_p(p) {
    const std::size_t m = p.hex.size() / 8;
    m_box.resize(6 * m);
    for (int d = 0; d < 3; ++d) m_lo[d] = std::numeric_limits<double>::infinity(), m_hi[d] = -m_lo[d];
    double size = 0;
    for (std::size_t e = 0; e < m; ++e) {
      double* b = &m_box[6 * e];
      for (int d = 0; d < 3; ++d) b[d] = std::numeric_limits<double>::infinity(), b[3 + d] = -b[d];
      for (int a = 0; a < 8; ++a)
        for (int d = 0; d < 3; ++d) {
          const double v = p.x[3 * p.hex[8 * e + a] + d];
          b[d] = std::min(b[d], v), b[3 + d] = std::max(b[3 + d], v);
        }
      for (int d = 0; d < 3; ++d) m_lo[d] = std::min(m_lo[d], b[d]), m_hi[d] = std::max(m_hi[d], b[3 + d]);
      size = std::max(size, std::max({b[3] - b[0], b[4] - b[1], b[5] - b[2]}));
    }
    m_size = size;
    // Cells: about as many as elements, none smaller than the element's typical extent.
    const double ext[3] = {m_hi[0] - m_lo[0], m_hi[1] - m_lo[1], m_hi[2] - m_lo[2]};
    const double h = std::max(std::cbrt(std::max(ext[0], 1e-9) * std::max(ext[1], 1e-9) * std::max(ext[2], 1e-9) / std::max<double>(1.0, m)), 1e-9);
    // (a flat extent gets one cell across, which multiplies the others: at most 8 cells per element)
    for (double hh = h;; hh *= 1.25) {
      std::size_t cells = 1;
      for (int d = 0; d < 3; ++d) {
        m_n[d] = std::clamp(static_cast<int>(ext[d] / hh), 1, 512);
        m_h[d] = std::max(ext[d], 1e-12) / m_n[d];
        cells *= static_cast<std::size_t>(m_n[d]);
      }
      if (cells <= 8 * m + 64) break;
    }
    std::vector<std::int64_t> count(static_cast<std::size_t>(m_n[0]) * m_n[1] * m_n[2] + 1, 0);
    auto range = [&](std::size_t e, int d, int& i0, int& i1) {
      i0 = std::clamp(static_cast<int>(std::floor((m_box[6 * e + d] - m_lo[d]) / m_h[d])), 0, m_n[d] - 1);
      i1 = std::clamp(static_cast<int>(std::floor((m_box[6 * e + 3 + d] - m_lo[d]) / m_h[d])), 0, m_n[d] - 1);
    };
    for (int pass = 0; pass < 2; ++pass) {
      if (pass == 1) {
        for (std::size_t c = 1; c < count.size(); ++c) count[c] += count[c - 1];
        m_cells.assign(count.back(), 0);
        m_start = count;
      }
      for (std::size_t e = 0; e < m; ++e) {
        int r[3][2];
        for (int d = 0; d < 3; ++d) range(e, d, r[d][0], r[d][1]);
        for (int i = r[0][0]; i <= r[0][1]; ++i)
          for (int j = r[1][0]; j <= r[1][1]; ++j)
            for (int k = r[2][0]; k <= r[2][1]; ++k) {
              const std::size_t c = (static_cast<std::size_t>(k) * m_n[1] + j) * m_n[0] + i;
              if (pass == 0) ++count[c + 1];
              else m_cells[m_start[c]++] = static_cast<std::int64_t>(e);
            }
      }
    }
    // m_start now holds the ends; shift back to the starts.
    for (std::size_t c = m_start.size() - 1; c > 0; --c) m_start[c] = m_start[c - 1];
    m_start[0] = 0;
  }

  /// The element containing x, -1 when none.
  long find(const Vec3& x) const {
    const double tol = 1e-9 * std::max(m_size, 1e-9);
    int ijk[3];
    for (int d = 0; d < 3; ++d) {
      if (x[d] < m_lo[d] - tol || x[d] > m_hi[d] + tol) return -1;
      ijk[d] = std::clamp(static_cast<int>(std::floor((x[d] - m_lo[d]) / m_h[d])), 0, m_n[d] - 1);
    }
    const std::size_t c = (static_cast<std::size_t>(ijk[2]) * m_n[1] + ijk[1]) * m_n[0] + ijk[0];
    for (std::int64_t q = m_start[c]; q < m_start[c + 1]; ++q) {
      const std::size_t e = static_cast<std::size_t>(m_cells[q]);
      const double* b = &m_box[6 * e];
      if (x[0] < b[0] - tol || x[0] > b[3] + tol || x[1] < b[1] - tol || x[1] > b[4] + tol || x[2] < b[2] - tol || x[2] > b[5] + tol) continue;
      if (inside(e, x)) return static_cast<long>(e);
    }
    return -1;
  }

 private:
  bool inside(std::size_t e, const Vec3& p) const {
    double X[8][3];
    for (int a = 0; a < 8; ++a)
      for (int d = 0; d < 3; ++d) X[a][d] = m_p.x[3 * m_p.hex[8 * e + a] + d];
    double xi[3] = {0, 0, 0}, J[3][3];
    Vec3 x;
    const double* b = &m_box[6 * e];
    const double scale = std::max({b[3] - b[0], b[4] - b[1], b[5] - b[2], 1e-12});
    for (int it = 0; it < 40; ++it) {
      hex_map(X, xi, x, J);
      const Vec3 r = sub(x, p);
      const double det = det3(J);
      if (!(std::abs(det) > 1e-300)) return false;
      // dxi = -J^-1 r (Cramer)
      double dxi[3];
      for (int c = 0; c < 3; ++c) {
        double M[3][3];
        for (int i = 0; i < 3; ++i)
          for (int k = 0; k < 3; ++k) M[i][k] = k == c ? -r[i] : J[i][k];
        dxi[c] = det3(M) / det;
      }
      double step = 0;
      for (int c = 0; c < 3; ++c) xi[c] = std::clamp(xi[c] + dxi[c], -3.0, 3.0), step = std::max(step, std::abs(dxi[c]));
      if (step < 1e-13) break;
    }
    hex_map(X, xi, x, J);
    if (norm(sub(x, p)) > 1e-9 * scale) return false;
    return std::abs(xi[0]) <= 1 + 1e-9 && std::abs(xi[1]) <= 1 + 1e-9 && std::abs(xi[2]) <= 1 + 1e-9;
  }

  const FormedPart& m_p;
  std::vector<double> m_box;
  double m_lo[3], m_hi[3], m_h[3], m_size = 0;
  int m_n[3];
  std::vector<std::int64_t> m_start, m_cells;
};

/// One sample point of a target element.
struct Sample {
  Vec3 x;
  double w;
  Vec3 normal;  ///< shells: unit normal of the mid-surface
};

/// Corner coordinates of target element e.
std::vector<Vec3> corners(const TargetMesh& t, std::size_t e) {
  std::vector<Vec3> c(geometry::corner_count(t.shapes[e]));
  for (std::size_t a = 0; a < c.size(); ++a) {
    const std::int64_t n = t.connectivity[t.offsets[e] + a];
    c[a] = {t.nodes[3 * n], t.nodes[3 * n + 1], t.nodes[3 * n + 2]};
  }
  return c;
}

/// The sampling rule of structural_map.hpp for target element e.
std::vector<Sample> samples(const TargetMesh& t, std::size_t e, int n) {
  std::vector<double> g, gw;
  gauss_legendre(n, g, gw);
  const std::vector<Vec3> X = corners(t, e);
  std::vector<Sample> s;
  switch (t.shapes[e]) {
    case TargetShape::hex8: {
      double C[8][3];
      for (int a = 0; a < 8; ++a)
        for (int d = 0; d < 3; ++d) C[a][d] = X[a][d];
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          for (int k = 0; k < n; ++k) {
            const double xi[3] = {g[i], g[j], g[k]};
            Vec3 x;
            double J[3][3];
            hex_map(C, xi, x, J);
            s.push_back({x, gw[i] * gw[j] * gw[k] * std::abs(det3(J)), {0, 0, 0}});
          }
      break;
    }
    case TargetShape::tet4: {
      const Vec3 a = sub(X[1], X[0]), b = sub(X[2], X[0]), c = sub(X[3], X[0]);
      const double det = std::abs(dot(a, cross(b, c)));
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j)
          for (int k = 0; k < n; ++k) {
            const double u = 0.5 * (g[i] + 1), v = 0.5 * (g[j] + 1), w = 0.5 * (g[k] + 1);
            const double l1 = u, l2 = v * (1 - u), l3 = w * (1 - u) * (1 - v);
            Vec3 x;
            for (int d = 0; d < 3; ++d) x[d] = X[0][d] + l1 * a[d] + l2 * b[d] + l3 * c[d];
            s.push_back({x, 0.125 * gw[i] * gw[j] * gw[k] * (1 - u) * (1 - u) * (1 - v) * det, {0, 0, 0}});
          }
      break;
    }
    case TargetShape::quad4: {
      constexpr int S[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          Vec3 x{0, 0, 0}, dxi{0, 0, 0}, deta{0, 0, 0};
          for (int q = 0; q < 4; ++q) {
            const double fx = 1 + S[q][0] * g[i], fy = 1 + S[q][1] * g[j];
            for (int d = 0; d < 3; ++d) {
              x[d] += 0.25 * fx * fy * X[q][d];
              dxi[d] += 0.25 * S[q][0] * fy * X[q][d];
              deta[d] += 0.25 * S[q][1] * fx * X[q][d];
            }
          }
          const Vec3 nn = cross(dxi, deta);
          s.push_back({x, gw[i] * gw[j] * norm(nn), unit(nn)});
        }
      break;
    }
    case TargetShape::tri3: {
      const Vec3 a = sub(X[1], X[0]), b = sub(X[2], X[0]), nn = cross(a, b);
      for (int i = 0; i < n; ++i)
        for (int j = 0; j < n; ++j) {
          const double u = 0.5 * (g[i] + 1), v = 0.5 * (g[j] + 1);
          const double l1 = u, l2 = v * (1 - u);
          Vec3 x;
          for (int d = 0; d < 3; ++d) x[d] = X[0][d] + l1 * a[d] + l2 * b[d];
          s.push_back({x, 0.25 * gw[i] * gw[j] * (1 - u) * norm(nn), unit(nn)});
        }
      break;
    }
  }
  return s;
}

/// Weighted statistics of one quality field.
struct Acc {
  std::size_t n = 0;
  double w = 0, s = 0, m = 0, s2 = 0, m2 = 0, d2 = 0, dmax = 0;
  void add(double weight, double src, double mapped) {
    if (!(weight > 0) || !std::isfinite(src) || !std::isfinite(mapped)) return;
    ++n;
    w += weight, s += weight * src, m += weight * mapped, s2 += weight * src * src, m2 += weight * mapped * mapped;
    d2 += weight * (src - mapped) * (src - mapped);
    dmax = std::max(dmax, std::abs(src - mapped));
  }
  MapField field(const std::string& name, const std::string& unit) const {
    MapField f;
    f.field = name, f.unit = unit, f.samples = n, f.weight = w;
    if (w > 0) {
      f.source_mean = s / w, f.mapped_mean = m / w, f.source_rms = std::sqrt(s2 / w), f.mapped_rms = std::sqrt(m2 / w);
      f.diff_rms = std::sqrt(d2 / w), f.diff_max = dmax;
    }
    return f;
  }
};

constexpr const char* A_NAMES[6] = {"A11", "A22", "A33", "A12", "A13", "A23"};

/// Angle (deg) between two fibre directions, sign-free (atan2 of |a x b| and |a . b|: acos
/// loses half the digits near 0).
double direction_angle(const double* a, const Vec3& b) {
  const Vec3 va{a[0], a[1], a[2]};
  return std::atan2(norm(cross(va, b)), std::abs(dot(va, b))) * 180.0 / M_PI;
}

/// The quality fields common to solids and shells: per located sample of a molding element,
/// its A and E1 against the mapped element's (ply's), or for a woven one its warp against the
/// mapped axis 1.
struct SampleQuality {
  Acc a[6], e1, warp;
  void add(const FormedPart& p, std::size_t src, double w, const double* mapped_A, const double* mapped_axes, double mapped_E1) {
    if (p.woven(src)) {
      warp.add(w, 0.0, direction_angle(&p.axes[9 * src], {mapped_axes[0], mapped_axes[1], mapped_axes[2]}));
      return;
    }
    for (int k = 0; k < 6; ++k) a[k].add(w, p.orientation[6 * src + k], mapped_A[k]);
    e1.add(w, p.E1[src], mapped_E1);
  }
  void write(StructuralMap& m) const {
    for (int k = 0; k < 6; ++k) m.fields.push_back(a[k].field(A_NAMES[k], "-"));
    m.fields.push_back(e1.field("E1 (LFT)", "MPa"));
    if (warp.n) m.fields.push_back(warp.field("WFT warp angle", "deg"));
  }
};

/// Axes of a woven element from the summed warps and normals (sign-aligned by the caller).
void woven_axes(const Vec3& warp, const Vec3& normal, double* axes) {
  const Vec3 e1 = unit(warp);
  Vec3 n = normal;
  const double p = dot(n, e1);
  for (int d = 0; d < 3; ++d) n[d] -= p * e1[d];
  const Vec3 e3 = unit(n), e2 = cross(e3, e1);
  for (int d = 0; d < 3; ++d) axes[d] = e1[d], axes[3 + d] = e2[d], axes[6 + d] = e3[d];
}

/// Sums of one material's share of a target element (or ply).
struct Share {
  double w = 0;
  double A[6] = {0, 0, 0, 0, 0, 0};
  Vec3 warp{0, 0, 0}, normal{0, 0, 0};
  bool oriented = false;  ///< warp/normal sign reference taken
  Vec3 ref1{0, 0, 0}, ref3{0, 0, 0};
  void add(const FormedPart& p, std::size_t s, double w_) {
    w += w_;
    if (p.woven(s)) {
      Vec3 a1{p.axes[9 * s], p.axes[9 * s + 1], p.axes[9 * s + 2]}, a3{p.axes[9 * s + 6], p.axes[9 * s + 7], p.axes[9 * s + 8]};
      if (!oriented) ref1 = a1, ref3 = a3, oriented = true;
      const double s1 = dot(a1, ref1) < 0 ? -1 : 1, s3 = dot(a3, ref3) < 0 ? -1 : 1;
      for (int d = 0; d < 3; ++d) warp[d] += w_ * s1 * a1[d], normal[d] += w_ * s3 * a3[d];
    } else {
      for (int k = 0; k < 6; ++k) A[k] += w_ * p.orientation[6 * s + k];
    }
  }
};

/// Shell line search: the intervals of the line x + t n, t in [-R, R], inside each molding
/// layer (structural_map.hpp).
struct Interval {
  double t0, t1;
  int layer;
};

std::vector<Interval> line_intervals(const Locator& loc, const FormedPart& p, const Vec3& x, const Vec3& n, double R, double h) {
  auto state = [&](double t) {
    const long e = loc.find({x[0] + t * n[0], x[1] + t * n[1], x[2] + t * n[2]});
    return e < 0 ? -1 : p.layer[e];
  };
  const int steps = std::clamp(static_cast<int>(std::ceil(2 * R / h)), 8, 8000);
  const double dt = 2 * R / steps;
  std::vector<Interval> out;
  double t_prev = -R;
  int s_prev = state(t_prev);
  double start = s_prev >= 0 ? t_prev : NaN;
  for (int i = 1; i <= steps; ++i) {
    const double t = -R + i * dt;
    const int s = state(t);
    if (s == s_prev) {
      t_prev = t;
      continue;
    }
    // bisection of the change between t_prev (s_prev) and t (s)
    double a = t_prev, b = t;
    for (int it = 0; it < 48 && b - a > 1e-12 * R; ++it) {
      const double c = 0.5 * (a + b);
      (state(c) == s_prev ? a : b) = c;
    }
    const double tc = 0.5 * (a + b);
    if (s_prev >= 0) out.push_back({start, tc, s_prev});
    start = tc;
    s_prev = s;
    t_prev = t;
  }
  if (s_prev >= 0) out.push_back({start, R, s_prev});
  return out;
}

std::string element_list_error(const TargetMesh& t, const std::vector<std::size_t>& bad, const FormedPart& p) {
  std::string s;
  for (std::size_t q = 0; q < std::min<std::size_t>(bad.size(), 10); ++q) {
    const std::size_t e = bad[q];
    Vec3 c{0, 0, 0};
    const auto X = corners(t, e);
    for (const Vec3& v : X)
      for (int d = 0; d < 3; ++d) c[d] += v[d] / static_cast<double>(X.size());
    s += fmt::format("{}element {} at ({:.6g}, {:.6g}, {:.6g}) mm", q ? "; " : "", t.element_ids[e], c[0], c[1], c[2]);
  }
  if (bad.size() > 10) s += fmt::format("; and {} more", bad.size() - 10);
  double lo[3], hi[3];
  for (int d = 0; d < 3; ++d) lo[d] = std::numeric_limits<double>::infinity(), hi[d] = -lo[d];
  for (std::size_t i = 0; i < p.x.size() / 3; ++i)
    for (int d = 0; d < 3; ++d) lo[d] = std::min(lo[d], p.x[3 * i + d]), hi[d] = std::max(hi[d], p.x[3 * i + d]);
  return fmt::format("{}: {} of {} target elements do not overlap the formed part (frame {}, which spans x {:.4g}..{:.4g}, "
                     "y {:.4g}..{:.4g}, z {:.4g}..{:.4g} mm): {}",
                     t.file, bad.size(), t.n_elements(), p.frame, lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], s);
}

std::string material_key(const FormedPart& p, int mat) { return p.material_names[mat]; }

/// Cards: per LFT material name, k-means of the eigenvalues of the items' A (elements or
/// plies), one card per group as the export; per woven material name one card.
void make_cards(StructuralMap& m, const FormedPart& p, const StructuralMapOptions& o, const std::vector<int>& item_material,
                const std::vector<double>& item_A, std::vector<int>& item_card, std::vector<double>& rel_error) {
  const std::size_t n = item_material.size();
  item_card.assign(n, -1);
  rel_error.assign(n, NaN);
  std::vector<std::string> names;
  for (int mat : item_material)
    if (mat >= 0 && std::find(names.begin(), names.end(), material_key(p, mat)) == names.end()) names.push_back(material_key(p, mat));
  auto density = [&](const std::string& name) {
    for (std::size_t e = 0; e < p.material.size(); ++e)
      if (p.material_names[p.material[e]] == name) return p.card_density[p.card[e]];
    return NaN;
  };
  for (const std::string& name : names) {
    std::vector<std::size_t> items;
    bool woven = false;
    for (std::size_t i = 0; i < n; ++i)
      if (item_material[i] >= 0 && material_key(p, item_material[i]) == name) {
        items.push_back(i);
        woven = p.material_types[item_material[i]] == "orthotropic";
      }
    const std::string safe = abaqus_safe_name(name);
    if (woven) {
      const int card = static_cast<int>(m.card_local.size());
      m.card_local.push_back(stiffness_global(OrthotropicParams{o.structure.wft.E1, o.structure.wft.E2, o.structure.wft.E3, o.structure.wft.nu12,
                                                                o.structure.wft.nu13, o.structure.wft.nu23, o.structure.wft.G12,
                                                                o.structure.wft.G13, o.structure.wft.G23}));
      m.card_names.push_back("M_" + safe);
      m.card_density.push_back(density(name));
      for (std::size_t i : items) item_card[i] = card, rel_error[i] = 0.0;
      continue;
    }
    const auto it = o.structure.lft.find(name);
    if (it == o.structure.lft.end())
      throw std::invalid_argument(fmt::format("map: no fibre and matrix properties for the LFT material '{}'", name));
    const LftMaterialSpec& spec = it->second;
    std::vector<double> pts(2 * items.size());
    for (std::size_t q = 0; q < items.size(); ++q) {
      double axes[9], l[3];
      orientation_axes(&item_A[6 * items[q]], axes, l);
      pts[2 * q] = l[0], pts[2 * q + 1] = l[1];
    }
    std::vector<int> card;
    std::vector<double> err;
    append_lft_cards(pts, spec, o.structure.model, o.structure.max_materials, "M_" + safe, density(name), m.card_local, m.card_names,
                     m.card_density, card, err);
    for (std::size_t q = 0; q < items.size(); ++q) item_card[items[q]] = card[q], rel_error[items[q]] = err[q];
  }
}

void grouping_summary(StructuralMap& m, const std::vector<double>& rel_error, const std::vector<int>& item_material, const FormedPart& p) {
  double sum = 0;
  std::size_t n = 0;
  for (std::size_t i = 0; i < rel_error.size(); ++i)
    if (item_material[i] >= 0 && p.material_types[item_material[i]] != "orthotropic" && std::isfinite(rel_error[i])) {
      m.max_rel_error = std::max(m.max_rel_error, rel_error[i]);
      sum += rel_error[i] * rel_error[i];
      ++n;
    }
  m.rms_rel_error = n ? std::sqrt(sum / n) : 0.0;
}

double card_E1(const StructuralMap& m, int card) { return stiffness::engineering_constants(m.card_local[card]).E1; }

void map_solids(StructuralMap& m, const FormedPart& p, const TargetMesh& t, const StructuralMapOptions& o, const Locator& loc) {
  const std::size_t M = t.n_elements();
  m.material.assign(M, -1);
  m.orientation.assign(6 * M, NaN);
  m.axes.assign(9 * M, 0.0);
  // per element: the located samples (for the quality after the cards are known)
  std::vector<std::vector<std::pair<long, double>>> found(M);
  std::vector<std::size_t> bad;
  double total = 0, covered = 0, other = 0;
  for (std::size_t e = 0; e < M; ++e) {
    const std::vector<Sample> s = samples(t, e, o.points);
    double we = 0, wf = 0;
    std::map<std::string, Share> shares;
    std::map<std::string, int> first_id;
    for (const Sample& q : s) {
      we += q.w;
      const long src = loc.find(q.x);
      if (src < 0) continue;
      wf += q.w;
      found[e].push_back({src, q.w});
      const std::string key = material_key(p, p.material[src]);
      shares[key].add(p, static_cast<std::size_t>(src), q.w);
      first_id.emplace(key, p.material[src]);
    }
    total += we, covered += wf;
    m.coverage[e] = we > 0 ? wf / we : 0.0;
    if (found[e].empty()) {
      bad.push_back(e);
      continue;
    }
    if (m.coverage[e] < 1.0 - 1e-12) ++m.partial;
    const auto best = std::max_element(shares.begin(), shares.end(), [](const auto& a, const auto& b) { return a.second.w < b.second.w; });
    if (shares.size() > 1) ++m.mixed, other += wf - best->second.w;
    const int mat = first_id.at(best->first);
    m.material[e] = mat;
    const Share& sh = best->second;
    if (p.material_types[mat] == "orthotropic") {
      woven_axes(sh.warp, sh.normal, &m.axes[9 * e]);
    } else {
      for (int k = 0; k < 6; ++k) m.orientation[6 * e + k] = sh.A[k] / sh.w;
      double l[3];
      orientation_axes(&m.orientation[6 * e], &m.axes[9 * e], l);
    }
  }
  if (!bad.empty()) throw std::invalid_argument(element_list_error(t, bad, p));
  m.covered_fraction = total > 0 ? covered / total : 0.0;
  m.mixed_fraction = covered > 0 ? other / covered : 0.0;
  std::vector<double> rel;
  make_cards(m, p, o, m.material, m.orientation, m.card, rel);
  grouping_summary(m, rel, m.material, p);
  // quality: every located sample of an element of the same material name
  SampleQuality q;
  for (std::size_t e = 0; e < M; ++e) {
    const std::string key = material_key(p, m.material[e]);
    const double mapped_E1 = card_E1(m, m.card[e]);
    for (const auto& [src, w] : found[e])
      if (material_key(p, p.material[src]) == key) q.add(p, src, w, &m.orientation[6 * e], &m.axes[9 * e], mapped_E1);
  }
  q.write(m);
}

void map_shells(StructuralMap& m, const FormedPart& p, const TargetMesh& t, const StructuralMapOptions& o, const Locator& loc) {
  const std::size_t M = t.n_elements();
  const double R = 1.5 * std::max(p.max_thickness, 1e-6);
  const double h = std::max(std::min(0.5 * p.min_height, R / 8), 1e-6 * R);
  std::int32_t n_layers = 0;
  for (std::int32_t l : p.layer) n_layers = std::max(n_layers, l + 1);
  // a material id per layer (the first element's)
  std::vector<int> layer_material(n_layers, -1);
  for (std::size_t e = 0; e < p.layer.size(); ++e)
    if (layer_material[p.layer[e]] < 0) layer_material[p.layer[e]] = p.material[e];
  std::vector<double> g4, w4;
  gauss_legendre(4, g4, w4);
  m.ply_offsets.assign(1, 0);
  m.offset.assign(M, 0.0);
  std::vector<std::size_t> bad;
  double total = 0, covered = 0;
  // per ply, for the quality: its samples (source element, weight) and the per-point thicknesses
  struct PlySamples {
    std::vector<std::pair<long, double>> src;
    std::vector<std::pair<double, double>> thickness;  ///< (weight, thickness at the point)
  };
  std::vector<PlySamples> ply_samples;
  for (std::size_t e = 0; e < M; ++e) {
    const std::vector<Sample> s = samples(t, e, o.points);
    double we = 0, wf = 0;
    std::vector<double> len_w(n_layers, 0.0), centre_w(n_layers, 0.0);
    std::vector<Share> share(n_layers);
    std::vector<std::vector<std::pair<long, double>>> src(n_layers);
    std::vector<std::vector<std::pair<double, double>>> thick(n_layers);
    for (const Sample& q : s) {
      we += q.w;
      const std::vector<Interval> iv = line_intervals(loc, p, q.x, q.normal, R, h);
      if (iv.empty()) continue;
      wf += q.w;
      std::vector<double> L(n_layers, 0.0);
      for (const Interval& i : iv) {
        const double len = i.t1 - i.t0;
        L[i.layer] += len;
        centre_w[i.layer] += q.w * len * 0.5 * (i.t0 + i.t1);
        for (int k = 0; k < 4; ++k) {
          const double tt = 0.5 * (i.t0 + i.t1) + 0.5 * len * g4[k];
          const long se = loc.find({q.x[0] + tt * q.normal[0], q.x[1] + tt * q.normal[1], q.x[2] + tt * q.normal[2]});
          if (se < 0 || p.layer[se] != i.layer) continue;
          const double w = q.w * 0.5 * len * w4[k];
          share[i.layer].add(p, static_cast<std::size_t>(se), w);
          src[i.layer].push_back({se, w});
        }
      }
      for (int l = 0; l < n_layers; ++l) {
        len_w[l] += q.w * L[l];
        thick[l].push_back({q.w, L[l]});
      }
    }
    total += we, covered += wf;
    m.coverage[e] = we > 0 ? wf / we : 0.0;
    if (!(wf > 0)) {
      bad.push_back(e);
      m.ply_offsets.push_back(static_cast<std::int64_t>(m.ply_layer.size()));
      continue;
    }
    if (m.coverage[e] < 1.0 - 1e-12) ++m.partial;
    // plies: the layers found, ordered by their centre along the normal
    std::vector<int> layers;
    double T = 0, centre = 0;
    for (int l = 0; l < n_layers; ++l)
      if (len_w[l] > 1e-12 * R * wf && share[l].w > 0) layers.push_back(l), T += len_w[l] / wf, centre += centre_w[l] / wf;
    std::sort(layers.begin(), layers.end(), [&](int a, int b) { return centre_w[a] / len_w[a] < centre_w[b] / len_w[b]; });
    m.offset[e] = T > 0 ? -(centre / T) / T : 0.0;
    if (std::abs(m.offset[e]) < 1e-12) m.offset[e] = 0.0;  // the mid-surface: no rounding noise in the deck
    for (int l : layers) {
      const int mat = layer_material[l];
      m.ply_layer.push_back(l);
      m.ply_material.push_back(mat);
      m.ply_thickness.push_back(len_w[l] / wf);
      double ori[6], axes[9];
      if (p.material_types[mat] == "orthotropic") {
        for (double& v : ori) v = NaN;
        woven_axes(share[l].warp, share[l].normal, axes);
      } else {
        for (int k = 0; k < 6; ++k) ori[k] = share[l].A[k] / share[l].w;
        double lam[3];
        orientation_axes(ori, axes, lam);
      }
      m.ply_orientation.insert(m.ply_orientation.end(), ori, ori + 6);
      m.ply_axes.insert(m.ply_axes.end(), axes, axes + 9);
      PlySamples ps;
      ps.src = std::move(src[l]);
      for (const auto& [w, L] : thick[l])
        if (w > 0) ps.thickness.push_back({w, L});
      ply_samples.push_back(std::move(ps));
    }
    m.ply_offsets.push_back(static_cast<std::int64_t>(m.ply_layer.size()));
  }
  if (!bad.empty()) throw std::invalid_argument(element_list_error(t, bad, p));
  m.covered_fraction = total > 0 ? covered / total : 0.0;
  std::vector<double> rel;
  make_cards(m, p, o, m.ply_material, m.ply_orientation, m.ply_card, rel);
  grouping_summary(m, rel, m.ply_material, p);
  SampleQuality q;
  std::vector<Acc> th(n_layers);
  for (std::size_t k = 0; k < m.ply_layer.size(); ++k) {
    const PlySamples& ps = ply_samples[k];
    for (const auto& [w, L] : ps.thickness) th[m.ply_layer[k]].add(w, L, m.ply_thickness[k]);
    const double mapped_E1 = card_E1(m, m.ply_card[k]);
    for (const auto& [se, w] : ps.src) q.add(p, se, w, &m.ply_orientation[6 * k], &m.ply_axes[9 * k], mapped_E1);
  }
  q.write(m);
  for (int l = 0; l < n_layers; ++l)
    if (th[l].n) m.fields.push_back(th[l].field(fmt::format("thickness {}", l < static_cast<int>(p.layer_names.size()) ? p.layer_names[l] : std::to_string(l)), "mm"));
}

std::string num(double v) { return std::isfinite(v) ? fmt::format("{:.9g}", v) : "null"; }

std::string json_escape(const std::string& s) {
  std::string o;
  for (char c : s) {
    if (c == '"' || c == '\\') o += '\\', o += c;
    else if (static_cast<unsigned char>(c) < 0x20) o += fmt::format("\\u{:04x}", static_cast<int>(c));
    else o += c;
  }
  return o;
}

}  // namespace

std::string StructuralMap::table() const {
  std::string s = fmt::format("mapping quality (frame {}, t = {:.6g} s; {} target {}, {} points per {}):\n", frame, time,
                              coverage.size(), shells ? "shells" : "solids", shells ? points * points : points * points * points,
                              shells ? "element (each a line through the laminate)" : "element");
  s += fmt::format("  covered: {:.4f} of the target's {} ({} elements partly outside the part){}\n", covered_fraction,
                   shells ? "area" : "volume", partial,
                   shells ? std::string() : fmt::format("; {} elements span several materials ({:.4f} of the covered volume is not their element's material)", mixed, mixed_fraction));
  s += fmt::format("  material cards: {}; grouping error of the LFT stiffness: max {:.3e}, rms {:.3e}\n", card_local.size(), max_rel_error, rms_rel_error);
  s += fmt::format("  {:<24} {:>6} {:>9} {:>12} {:>12} {:>12} {:>12} {:>12} {:>12}\n", "field", "unit", "samples", "source mean", "mapped mean",
                   "source rms", "mapped rms", "diff rms", "diff max");
  for (const MapField& f : fields)
    s += fmt::format("  {:<24} {:>6} {:>9} {:>12.6g} {:>12.6g} {:>12.6g} {:>12.6g} {:>12.4g} {:>12.4g}\n", f.field, f.unit, f.samples, f.source_mean,
                     f.mapped_mean, f.source_rms, f.mapped_rms, f.diff_rms, f.diff_max);
  return s;
}

std::string StructuralMap::json() const {
  std::string rows;
  for (const MapField& f : fields)
    rows += fmt::format("{}\n    {{\"field\": \"{}\", \"unit\": \"{}\", \"samples\": {}, \"weight\": {}, \"source_mean\": {}, \"mapped_mean\": {}, "
                        "\"source_rms\": {}, \"mapped_rms\": {}, \"diff_rms\": {}, \"diff_max\": {}}}",
                        rows.empty() ? "" : ",", f.field, f.unit, f.samples, num(f.weight), num(f.source_mean), num(f.mapped_mean),
                        num(f.source_rms), num(f.mapped_rms), num(f.diff_rms), num(f.diff_max));
  return fmt::format("{{\n  \"target\": \"{}\", \"frame\": {}, \"time\": {}, \"kind\": \"{}\", \"elements\": {}, \"points_per_direction\": {},\n"
                     "  \"covered_fraction\": {}, \"partial_elements\": {}, \"mixed_elements\": {}, \"mixed_fraction\": {},\n"
                     "  \"cards\": {}, \"grouping_error_max\": {}, \"grouping_error_rms\": {},\n  \"fields\": [{}\n  ]\n}}\n",
                     json_escape(target), frame, num(time), shells ? "shell" : "solid", coverage.size(), points, num(covered_fraction), partial, mixed,
                     num(mixed_fraction), card_local.size(), num(max_rel_error), num(rms_rel_error), rows);
}

StructuralMap map_structure(const FormedPart& part, const TargetMesh& target, const StructuralMapOptions& o) {
  if (o.points < 2 || o.points > 12) throw std::invalid_argument(fmt::format("map: --points {} (admissible 2..12)", o.points));
  if (o.structure.max_materials < 1)
    throw std::invalid_argument(fmt::format("map: structure.max_materials = {} (admissible >= 1)", o.structure.max_materials));
  StructuralMap m;
  m.frame = part.frame;
  m.time = part.time;
  m.shells = target.shells;
  m.points = o.points;
  m.target = std::filesystem::path(target.file).filename().string();
  m.coverage.assign(target.n_elements(), 0.0);
  const Locator loc(part);
  // A degenerate target element (zero volume or area) has no points to map with.
  std::vector<std::size_t> flat;
  for (std::size_t e = 0; e < target.n_elements(); ++e) {
    double w = 0, size = 0;
    for (const Sample& q : samples(target, e, 2)) w += q.w;
    const auto X = corners(target, e);
    for (const Vec3& a : X) size = std::max(size, norm(sub(a, X[0])));
    if (!(w > 1e-12 * std::pow(size, target.shells ? 2 : 3))) flat.push_back(e);
  }
  if (!flat.empty()) {
    std::string ids;
    for (std::size_t q = 0; q < std::min<std::size_t>(flat.size(), 10); ++q) ids += fmt::format("{}{}", q ? ", " : "", target.element_ids[flat[q]]);
    throw std::invalid_argument(fmt::format("{}: {} target elements have no {} (degenerate): {}{}", target.file, flat.size(),
                                            target.shells ? "area" : "volume", ids,
                                            flat.size() > 10 ? fmt::format(" and {} more", flat.size() - 10) : std::string()));
  }
  if (target.shells) map_shells(m, part, target, o, loc);
  else map_solids(m, part, target, o, loc);
  return m;
}

void write_mapped_abaqus(const StructuralMap& m, const FormedPart& p, const TargetMesh& t, const std::string& path) {
  std::ofstream out(path);
  if (!out) throw IoError(fmt::format("{}: cannot be written", path));
  out << "*HEADING\n" << fmt::format("{} (lamiflow map onto {}, frame {}, t = {:.6g} s)\n", p.title, std::filesystem::path(t.file).filename().string(), m.frame, m.time);
  out << "** lamiflow map: units mm, N, MPa; node and element ids and types = the target mesh's\n";
  {
    std::istringstream tab(m.table());
    std::string line;
    while (std::getline(tab, line)) out << "** " << line << "\n";
  }
  out << "*NODE, NSET=NALL\n";
  for (std::size_t i = 0; i < t.n_nodes(); ++i)
    out << fmt::format("{}, {:.9g}, {:.9g}, {:.9g}\n", t.node_ids[i], t.nodes[3 * i], t.nodes[3 * i + 1], t.nodes[3 * i + 2]);
  for (std::size_t e = 0; e < t.n_elements(); ++e) {
    if (e == 0 || t.types[e] != t.types[e - 1]) out << "*ELEMENT, TYPE=" << t.types[e] << ", ELSET=EALL\n";
    out << t.element_ids[e];
    for (std::int64_t k = t.offsets[e]; k < t.offsets[e + 1]; ++k) out << ", " << t.node_ids[t.connectivity[k]];
    out << "\n";
  }
  out << abaqus_bbox_nsets(t.nodes, t.node_ids);
  for (std::size_t k = 0; k < m.card_names.size(); ++k) {
    out << "*MATERIAL, NAME=" << m.card_names[k] << "\n";
    if (m.shells) {
      const stiffness::Engineering c = stiffness::engineering_constants(m.card_local[k]);
      out << fmt::format("*ELASTIC, TYPE=ENGINEERING CONSTANTS\n{:.10g}, {:.10g}, {:.10g}, {:.10g}, {:.10g}, {:.10g}, {:.10g}, {:.10g}\n{:.10g}\n",
                         c.E1, c.E2, c.E3, c.nu12, c.nu13, c.nu23, c.G12, c.G13, c.G23);
    } else {
      out << "*ELASTIC, TYPE=ANISO\n" << abaqus_aniso_lines(m.card_local[k]);
    }
    if (std::isfinite(m.card_density[k])) out << fmt::format("*DENSITY\n{:.6g}\n", m.card_density[k]);
  }
  for (std::size_t e = 0; e < t.n_elements(); ++e) {
    const std::int64_t id = t.element_ids[e];
    out << fmt::format("*ELSET, ELSET=E{}\n{}\n", id, id);
    if (!m.shells) {
      const double* a = &m.axes[9 * e];
      out << fmt::format("*ORIENTATION, NAME=O{}, SYSTEM=RECTANGULAR\n{:.12g}, {:.12g}, {:.12g}, {:.12g}, {:.12g}, {:.12g}\n", id, a[0], a[1], a[2], a[3], a[4], a[5]);
      out << fmt::format("*SOLID SECTION, ELSET=E{}, MATERIAL={}, ORIENTATION=O{}\n", id, m.card_names[m.card[e]], id);
      continue;
    }
    for (std::int64_t k = m.ply_offsets[e]; k < m.ply_offsets[e + 1]; ++k) {
      const double* a = &m.ply_axes[9 * k];
      out << fmt::format("*ORIENTATION, NAME=O{}_{}, SYSTEM=RECTANGULAR\n{:.12g}, {:.12g}, {:.12g}, {:.12g}, {:.12g}, {:.12g}\n", id, k - m.ply_offsets[e] + 1,
                         a[0], a[1], a[2], a[3], a[4], a[5]);
    }
    out << fmt::format("*SHELL SECTION, ELSET=E{}, COMPOSITE, OFFSET={:.9g}\n", id, m.offset[e]);
    for (std::int64_t k = m.ply_offsets[e]; k < m.ply_offsets[e + 1]; ++k)
      out << fmt::format("{:.9g}, 3, {}, O{}_{}, {}\n", m.ply_thickness[k], m.card_names[m.ply_card[k]], id, k - m.ply_offsets[e] + 1,
                         m.ply_layer[k] < static_cast<int>(p.layer_names.size()) ? p.layer_names[m.ply_layer[k]] : std::to_string(m.ply_layer[k]));
  }
  out.close();
  if (!out) throw IoError(fmt::format("{}: the write failed", path));
}

std::string map_json_path(const std::string& output) {
  std::filesystem::path p(output);
  if (p.extension() == ".inp") p.replace_extension("");
  return p.string() + ".map.json";
}

StructuralMap map_run(const std::string& run, const TargetMesh& target, const std::string& output, const StructuralMapOptions& o) {
  const FormedPart part = read_formed_part(run, o.structure);
  const StructuralMap m = map_structure(part, target, o);
  write_mapped_abaqus(m, part, target, output);
  write_file_atomic(map_json_path(output), m.json());
  return m;
}

}  // namespace lamiflow::reports
