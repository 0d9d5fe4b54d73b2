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
[[gnu::always_inline]] inline T max_face_area_sq(const T (&x)[8], const T (&y)[8], const T (&z)[8]) {
  T best = T(0);
#pragma GCC unroll 8
  for (int f = 0; f < 6; ++f) {
    const int p0 = FACES[f][0], p1 = FACES[f][1], p2 = FACES[f][2], p3 = FACES[f][3];
    const T d1x = x[p2] - x[p0], d1y = y[p2] - y[p0], d1z = z[p2] - z[p0];
    const T d2x = x[p3] - x[p1], d2y = y[p3] - y[p1], d2z = z[p3] - z[p1];
    const T cx = d1y * d2z - d1z * d2y, cy = d1z * d2x - d1x * d2z, cz = d1x * d2y - d1y * d2x;
    const T a2 = T(0.25) * (cx * cx + cy * cy + cz * cz);
    best = kernel::larger(a2, best);
  }
  return best;
}

/// Nodal forces f_a = -P g_a - sum_alpha h_a^alpha r^alpha (3 components per node).
template <class T>
[[gnu::always_inline]] inline void assemble_forces(const Mat3<T>& p, const T (&r)[4][3], T (&fx)[8], T (&fy)[8], T (&fz)[8]) {
#pragma GCC unroll 8
  for (int a = 0; a < 8; ++a) {
    const T g0 = T(0.125 * XI[a]), g1 = T(0.125 * ETA[a]), g2 = T(0.125 * ZETA[a]);
    T f[3];
#pragma GCC unroll 8
    for (int i = 0; i < 3; ++i) {
      f[i] = -(p.m[i][0] * g0 + p.m[i][1] * g1 + p.m[i][2] * g2) -
             (T(H[0][a]) * r[0][i] + T(H[1][a]) * r[1][i] + T(H[2][a]) * r[2][i] + T(H[3][a]) * r[3][i]);
    }
    fx[a] = f[0];
    fy[a] = f[1];
    fz[a] = f[2];
  }
}

}  // namespace lamiflow::hex8
