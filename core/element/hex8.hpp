#pragma once
/// \file hex8.hpp
/// One-point (centroid) 8-node hexahedron with Flanagan-Belytschko hourglass vectors.
///
/// Notation (Flanagan & Belytschko 1981, IJNME 17): g_a = dN_a/dxi at the centroid,
/// g_a = (xi_a, eta_a, zeta_a)/8 with xi_a = +-1 (VTK node order); the hourglass base vectors
/// h^1 = xi eta, h^2 = eta zeta, h^3 = zeta xi, h^4 = xi eta zeta at the nodes. With the
/// Jacobian J = dx/dxi = sum_a x_a (x) g_a the centroid gradients are b_a = J^-T g_a and the
/// hourglass shape vectors gamma_a^alpha = (h_a^alpha - (h^alpha . x) . b_a) / 8, which are
/// orthogonal to every linear field. Everything below is written so that the per-element
/// work is sums of +-terms and a few 3x3 products (no per-node b_a is ever formed):
///   L  = (dv/dxi) J^-1                       velocity gradient
///   f_a = -P g_a - sum_alpha h_a^alpha r^alpha  nodal force, P = V sigma J^-T - Q
/// All functions are templated on the scalar: double, or kernel::Pack for W elements at once
/// (STYLE.md 3). Node fields are passed as references to arrays, never decayed pointers, and
/// the short loops carry unroll pragmas, so that every access has a constant index and the
/// compiler keeps the values in registers.
#include <algorithm>
#include <cmath>

#include "core/element/kernel_common.hpp"
#include "core/tensor.hpp"

namespace lamiflow::hex8 {

/// Parametric node signs in VTK order.
inline constexpr double XI[8] = {-1, 1, 1, -1, -1, 1, 1, -1};
inline constexpr double ETA[8] = {-1, -1, 1, 1, -1, -1, 1, 1};
inline constexpr double ZETA[8] = {-1, -1, -1, -1, 1, 1, 1, 1};
/// Hourglass base vectors h^alpha_a.
inline constexpr double H[4][8] = {
    {1, -1, 1, -1, 1, -1, 1, -1},   // xi eta
    {1, 1, -1, -1, -1, -1, 1, 1},   // eta zeta
    {1, -1, -1, 1, -1, 1, 1, -1},   // zeta xi
    {-1, 1, -1, 1, 1, -1, 1, -1}};  // xi eta zeta
/// Faces as node quadruples (VTK order), outward or inward: only their areas are used.
/// A namespace-scope constant so that, once the face loop is unrolled, every node index is a
/// compile-time constant: a local table is materialised on the stack and turns the node
/// arrays into indexed memory, which blocks the SIMD vectorisation of the element loops.
inline constexpr int FACES[6][4] = {{0, 1, 2, 3}, {4, 5, 6, 7}, {0, 1, 5, 4},
                                    {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};

/// One row of dq/dxi: row_j = sum_a q_a g_aj for one component q of a nodal field.
template <class T>
[[gnu::always_inline]] inline void parametric_gradient_row(const T (&q)[8], T (&row)[3]) {
  T s0 = T(0), s1 = T(0), s2 = T(0);
#pragma GCC unroll 8
  for (int a = 0; a < 8; ++a) {
    s0 += T(XI[a]) * q[a];
    s1 += T(ETA[a]) * q[a];
    s2 += T(ZETA[a]) * q[a];
  }
  row[0] = T(0.125) * s0;
  row[1] = T(0.125) * s1;
  row[2] = T(0.125) * s2;
}

/// dq/dxi at the centroid for a nodal field q (8 values per component): M_ij = sum_a q_ai g_aj.
template <class T>
[[gnu::always_inline]] inline Mat3<T> parametric_gradient(const T (&qx)[8], const T (&qy)[8], const T (&qz)[8]) {
  Mat3<T> m;
  parametric_gradient_row(qx, m.m[0]);
  parametric_gradient_row(qy, m.m[1]);
  parametric_gradient_row(qz, m.m[2]);
  return m;
}

/// h^alpha . q for the four hourglass modes (per component).
template <class T>
[[gnu::always_inline]] inline void hourglass_moments(const T (&qx)[8], const T (&qy)[8], const T (&qz)[8], T (&hq)[4][3]) {
#pragma GCC unroll 8
  for (int al = 0; al < 4; ++al) {
    T s0 = T(0), s1 = T(0), s2 = T(0);
#pragma GCC unroll 8
    for (int a = 0; a < 8; ++a) {
      s0 += T(H[al][a]) * qx[a];
      s1 += T(H[al][a]) * qy[a];
      s2 += T(H[al][a]) * qz[a];
    }
    hq[al][0] = s0;
    hq[al][1] = s1;
    hq[al][2] = s2;
  }
}

template <class T>
[[gnu::always_inline]] inline Mat3<T> inverse(const Mat3<T>& a, T d) {
  const T r = T(1) / d;
  Mat3<T> b;
  b.m[0][0] = (a.m[1][1] * a.m[2][2] - a.m[1][2] * a.m[2][1]) * r;
  b.m[0][1] = (a.m[0][2] * a.m[2][1] - a.m[0][1] * a.m[2][2]) * r;
  b.m[0][2] = (a.m[0][1] * a.m[1][2] - a.m[0][2] * a.m[1][1]) * r;
  b.m[1][0] = (a.m[1][2] * a.m[2][0] - a.m[1][0] * a.m[2][2]) * r;
  b.m[1][1] = (a.m[0][0] * a.m[2][2] - a.m[0][2] * a.m[2][0]) * r;
  b.m[1][2] = (a.m[0][2] * a.m[1][0] - a.m[0][0] * a.m[1][2]) * r;
  b.m[2][0] = (a.m[1][0] * a.m[2][1] - a.m[1][1] * a.m[2][0]) * r;
  b.m[2][1] = (a.m[0][1] * a.m[2][0] - a.m[0][0] * a.m[2][1]) * r;
  b.m[2][2] = (a.m[0][0] * a.m[1][1] - a.m[0][1] * a.m[1][0]) * r;
  return b;
}

template <class T>
[[gnu::always_inline]] inline Mat3<T> matmul(const Mat3<T>& a, const Mat3<T>& b) {
  Mat3<T> c;
#pragma GCC unroll 8
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < 3; ++j) c.m[i][j] = a.m[i][0] * b.m[0][j] + a.m[i][1] * b.m[1][j] + a.m[i][2] * b.m[2][j];
  return c;
}

/// a * b^T
template <class T>
[[gnu::always_inline]] inline Mat3<T> matmul_bt(const Mat3<T>& a, const Mat3<T>& b) {
  Mat3<T> c;
#pragma GCC unroll 8
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < 3; ++j) c.m[i][j] = a.m[i][0] * b.m[j][0] + a.m[i][1] * b.m[j][1] + a.m[i][2] * b.m[j][2];
  return c;
}

/// Symmetric tensor times a general matrix: S M.
template <class T>
[[gnu::always_inline]] inline Mat3<T> sym_matmul(const Sym3<T>& s, const Mat3<T>& b) {
  Mat3<T> c;
  const T r[3][3] = {{s.xx, s.xy, s.xz}, {s.xy, s.yy, s.yz}, {s.xz, s.yz, s.zz}};
#pragma GCC unroll 8
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < 3; ++j) c.m[i][j] = r[i][0] * b.m[0][j] + r[i][1] * b.m[1][j] + r[i][2] * b.m[2][j];
  return c;
}

/// Symmetric tensor times the transpose of a general matrix: S M^T.
template <class T>
[[gnu::always_inline]] inline Mat3<T> sym_matmul_bt(const Sym3<T>& s, const Mat3<T>& b) {
  Mat3<T> c;
  const T r[3][3] = {{s.xx, s.xy, s.xz}, {s.xy, s.yy, s.yz}, {s.xz, s.yz, s.zz}};
#pragma GCC unroll 8
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 8
    for (int j = 0; j < 3; ++j) c.m[i][j] = r[i][0] * b.m[j][0] + r[i][1] * b.m[j][1] + r[i][2] * b.m[j][2];
  return c;
}

/// c^alpha = J^-1 (h^alpha . x): the hourglass correction vectors of gamma.
template <class T>
[[gnu::always_inline]] inline void hourglass_c(const Mat3<T>& jinv, const T (&hx)[4][3], T (&c)[4][3]) {
#pragma GCC unroll 8
  for (int al = 0; al < 4; ++al)
#pragma GCC unroll 8
    for (int k = 0; k < 3; ++k)
      c[al][k] = jinv.m[k][0] * hx[al][0] + jinv.m[k][1] * hx[al][1] + jinv.m[k][2] * hx[al][2];
}

/// Squared largest face area of the hexahedron (for the characteristic length V / A_max).
template <class T>
[[gnu::always_inline]] inline T max_face_area_sq(const T (&x)[8], const T (&y)[8], const T (&z)[8]);

/// Squared largest face area of the hexahedron, and in `side` the squared largest area of the
/// four faces that contain the zeta edges (0-4, 1-5, 2-6, 3-7): V / sqrt(side) is the in-plane
/// characteristic length of a layered (extruded) element, the length of the modes in which each
/// zeta edge moves rigidly (selective mass scaling, core/README.md "Mass scaling").
template <class T>
[[gnu::always_inline]] inline T max_face_area_sq(const T (&x)[8], const T (&y)[8], const T (&z)[8], T& side) {
  T best = T(0);
  side = T(0);
#pragma GCC unroll 8
  for (int f = 0; f < 6; ++f) {
    const int p0 = FACES[f][0], p1 = FACES[f][1], p2 = FACES[f][2], p3 = FACES[f][3];
    const T d1x = x[p2] - x[p0], d1y = y[p2] - y[p0], d1z = z[p2] - z[p0];
    const T d2x = x[p3] - x[p1], d2y = y[p3] - y[p1], d2z = z[p3] - z[p1];
    const T cx = d1y * d2z - d1z * d2y, cy = d1z * d2x - d1x * d2z, cz = d1x * d2y - d1y * d2x;
    const T a2 = T(0.25) * (cx * cx + cy * cy + cz * cz);
    best = kernel::larger(a2, best);
    if (f >= 2) side = kernel::larger(a2, side);
  }
  return best;
}

template <class T>
[[gnu::always_inline]] inline T max_face_area_sq(const T (&x)[8], const T (&y)[8], const T (&z)[8]) {
  T side;  // unused: inlined, its maxima are dropped
  return max_face_area_sq(x, y, z, side);
}

/// Neighbours of each node (VTK order) along +-xi, +-eta, +-zeta.
inline constexpr int CORNER_NEIGHBOURS[8][3] = {{1, 3, 4}, {0, 2, 5}, {3, 1, 6}, {2, 0, 7},
                                                {5, 7, 0}, {4, 6, 1}, {7, 5, 2}, {6, 4, 3}};

/// Corner scaled Jacobian of the hexahedron (the usual quality measure, e.g. Verdict's
/// "scaled Jacobian"): the smallest over the eight corners of det[e_xi, e_eta, e_zeta] /
/// (|e_xi| |e_eta| |e_zeta|), e_k the edge from the corner towards +xi_k. 1 for a cube, <= 0
/// where a corner is inverted; the one-point Jacobian at the centroid does not see a corner
/// folded over while the centroid volume stays positive.
inline double corner_scaled_jacobian(const double (&x)[8], const double (&y)[8], const double (&z)[8]) {
  double q = 1.0;
  for (int a = 0; a < 8; ++a) {
    const double s[3] = {XI[a], ETA[a], ZETA[a]};
    double e[3][3];
    for (int k = 0; k < 3; ++k) {
      const int b = CORNER_NEIGHBOURS[a][k];
      e[k][0] = -s[k] * (x[b] - x[a]);
      e[k][1] = -s[k] * (y[b] - y[a]);
      e[k][2] = -s[k] * (z[b] - z[a]);
    }
    const double d = e[0][0] * (e[1][1] * e[2][2] - e[1][2] * e[2][1]) - e[0][1] * (e[1][0] * e[2][2] - e[1][2] * e[2][0]) +
                     e[0][2] * (e[1][0] * e[2][1] - e[1][1] * e[2][0]);
    const double n = std::sqrt((e[0][0] * e[0][0] + e[0][1] * e[0][1] + e[0][2] * e[0][2]) *
                               (e[1][0] * e[1][0] + e[1][1] * e[1][1] + e[1][2] * e[1][2]) *
                               (e[2][0] * e[2][0] + e[2][1] * e[2][1] + e[2][2] * e[2][2]));
    q = std::min(q, n > 0.0 ? d / n : -1.0);
  }
  return q;
}

// The eight nodal sign patterns 1, xi, eta, zeta, xi eta, eta zeta, zeta xi, xi eta zeta are
// the rows of an 8x8 Walsh-Hadamard matrix (node a <-> the bits xi_a > 0, eta_a > 0,
// zeta_a > 0). All sums sum_a s_a q_a of a nodal field then take the 24 additions of a fast
// Walsh-Hadamard transform instead of 7 x 8 multiply-adds, and the nodal forces, a sum of
// patterns, take the 24 of the inverse. Same sums, other order: results agree to round-off.

/// Pattern sums of one nodal component q (VTK order): s_xi = sum_a xi_a q_a, s_eta, s_zeta
/// likewise, s_h[alpha] = h^alpha . q (alpha in the order of H).
template <class T>
[[gnu::always_inline]] inline void walsh_sums(const T (&q)[8], T& s_xi, T& s_eta, T& s_zeta, T (&s_h)[4]) {
  // xi: VTK pairs (0,1), (3,2), (4,5), (7,6) are (xi-, xi+) at fixed eta, zeta.
  const T a0 = q[1] + q[0], a1 = q[1] - q[0];  // eta-, zeta-
  const T a2 = q[2] + q[3], a3 = q[2] - q[3];  // eta+, zeta-
  const T a4 = q[5] + q[4], a5 = q[5] - q[4];  // eta-, zeta+
  const T a6 = q[6] + q[7], a7 = q[6] - q[7];  // eta+, zeta+
  // eta: (1, xi) parts of eta- and eta+.
  const T b0 = a2 + a0, b2 = a2 - a0, b1 = a3 + a1, b3 = a3 - a1;  // zeta-: 1, eta, xi, xi eta
  const T b4 = a6 + a4, b6 = a6 - a4, b5 = a7 + a5, b7 = a7 - a5;  // zeta+
  // zeta.
  s_zeta = b4 - b0;
  s_xi = b5 + b1;
  s_eta = b6 + b2;
  s_h[0] = b7 + b3;  // xi eta
  s_h[1] = b6 - b2;  // eta zeta
  s_h[2] = b5 - b1;  // zeta xi
  s_h[3] = b7 - b3;  // xi eta zeta
}

/// Row i of dq/dxi (as parametric_gradient) and column i of h^alpha . q (as hourglass_moments)
/// for component i of a vector field, in one transform.
template <class T>
[[gnu::always_inline]] inline void gradient_and_moments_row(const T (&q)[8], int i, Mat3<T>& grad,
                                                            T (&hq)[4][3]) {
  T sx, se, sz, sh[4];
  walsh_sums(q, sx, se, sz, sh);
  grad.m[i][0] = T(0.125) * sx;
  grad.m[i][1] = T(0.125) * se;
  grad.m[i][2] = T(0.125) * sz;
#pragma GCC unroll 4
  for (int al = 0; al < 4; ++al) hq[al][i] = sh[al];
}

/// dq/dxi and h^alpha . q of a vector field with one Walsh-Hadamard transform per component.
template <class T>
[[gnu::always_inline]] inline void gradient_and_moments(const T (&qx)[8], const T (&qy)[8], const T (&qz)[8],
                                                        Mat3<T>& grad, T (&hq)[4][3]) {
  gradient_and_moments_row(qx, 0, grad, hq);
  gradient_and_moments_row(qy, 1, grad, hq);
  gradient_and_moments_row(qz, 2, grad, hq);
}

/// The nodal values f_a = c_xi xi_a + c_eta eta_a + c_zeta zeta_a + sum_alpha c_h[alpha] h_a^alpha
/// (the inverse of walsh_sums without the constant pattern), VTK order.
template <class T>
[[gnu::always_inline]] inline void walsh_nodal(T c_xi, T c_eta, T c_zeta, const T (&c_h)[4], T (&f)[8]) {
  // zeta-: coefficients of 1, xi, eta, xi eta; zeta+ likewise.
  const T b0 = -c_zeta, b1 = c_xi - c_h[2], b2 = c_eta - c_h[1], b3 = c_h[0] - c_h[3];
  const T b4 = c_zeta, b5 = c_xi + c_h[2], b6 = c_eta + c_h[1], b7 = c_h[0] + c_h[3];
  // eta- and eta+: coefficients of 1 and xi.
  const T a0 = b0 - b2, a1 = b1 - b3, a2 = b0 + b2, a3 = b1 + b3;  // zeta-
  const T a4 = b4 - b6, a5 = b5 - b7, a6 = b4 + b6, a7 = b5 + b7;  // zeta+
  f[0] = a0 - a1;
  f[1] = a0 + a1;
  f[2] = a2 + a3;
  f[3] = a2 - a3;
  f[4] = a4 - a5;
  f[5] = a4 + a5;
  f[6] = a6 + a7;
  f[7] = a6 - a7;
}

/// Component i of the nodal forces f_a = -P g_a - sum_alpha h_a^alpha r^alpha.
template <class T>
[[gnu::always_inline]] inline void assemble_forces_row(const Mat3<T>& p, const T (&r)[4][3], int i, T (&f)[8]) {
  const T c_h[4] = {-r[0][i], -r[1][i], -r[2][i], -r[3][i]};
  walsh_nodal(T(-0.125) * p.m[i][0], T(-0.125) * p.m[i][1], T(-0.125) * p.m[i][2], c_h, f);
}

/// Nodal forces f_a = -P g_a - sum_alpha h_a^alpha r^alpha (3 components per node), by the
/// inverse Walsh-Hadamard transform (g_a = (xi_a, eta_a, zeta_a) / 8).
template <class T>
[[gnu::always_inline]] inline void assemble_forces(const Mat3<T>& p, const T (&r)[4][3], T (&fx)[8], T (&fy)[8], T (&fz)[8]) {
  assemble_forces_row(p, r, 0, fx);
  assemble_forces_row(p, r, 1, fy);
  assemble_forces_row(p, r, 2, fz);
}

}  // namespace lamiflow::hex8
