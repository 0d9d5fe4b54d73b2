#pragma once
/// \file tensor.hpp
/// Small fixed-size tensors for the element and material kernels.
///
/// Storage conventions (fixed by the project, see README.md "Conventions and glossary"):
/// - Sym3: symmetric 3x3 tensor, components in the order 11, 22, 33, 12, 13, 23,
///   tensor components (no factor 2 on the shear terms).
/// - Mat3: general 3x3 tensor, row-major, m[i][j] = M_ij. For a velocity gradient
///   L_ij = dv_i/dx_j.
/// - Spin: the three independent components of an antisymmetric tensor
///   W = [[0, w12, w13], [-w12, 0, w23], [-w13, -w23, 0]].
/// Everything is templated on the scalar so that the same law runs for double,
/// float and SIMD lanes (STYLE.md section 3).
#include <cmath>

namespace lamiflow {

template <class T>
struct Sym3 {
  T xx{}, yy{}, zz{}, xy{}, xz{}, yz{};
};

template <class T>
struct Mat3 {
  T m[3][3]{};
};

template <class T>
struct Spin {
  T w12{}, w13{}, w23{};
};

template <class T>
inline Sym3<T> identity_sym() {
  return {T(1), T(1), T(1), T(0), T(0), T(0)};
}

template <class T>
inline T trace(const Sym3<T>& a) {
  return a.xx + a.yy + a.zz;
}

/// Double contraction A:B of two symmetric tensors.
template <class T>
inline T ddot(const Sym3<T>& a, const Sym3<T>& b) {
  return a.xx * b.xx + a.yy * b.yy + a.zz * b.zz + T(2) * (a.xy * b.xy + a.xz * b.xz + a.yz * b.yz);
}

template <class T>
inline Sym3<T> operator+(const Sym3<T>& a, const Sym3<T>& b) {
  return {a.xx + b.xx, a.yy + b.yy, a.zz + b.zz, a.xy + b.xy, a.xz + b.xz, a.yz + b.yz};
}

template <class T>
inline Sym3<T> operator-(const Sym3<T>& a, const Sym3<T>& b) {
  return {a.xx - b.xx, a.yy - b.yy, a.zz - b.zz, a.xy - b.xy, a.xz - b.xz, a.yz - b.yz};
}

template <class T>
inline Sym3<T> operator*(T s, const Sym3<T>& a) {
  return {s * a.xx, s * a.yy, s * a.zz, s * a.xy, s * a.xz, s * a.yz};
}

/// Deviatoric part a - tr(a)/3 I.
template <class T>
inline Sym3<T> dev(const Sym3<T>& a) {
  const T m = trace(a) / T(3);
  return {a.xx - m, a.yy - m, a.zz - m, a.xy, a.xz, a.yz};
}

/// Symmetric product sym(A B) = (A B + B A)/2 of two symmetric tensors.
template <class T>
inline Sym3<T> sym_product(const Sym3<T>& a, const Sym3<T>& b) {
  // (A B)_ij = A_ik B_kj
  const T ab11 = a.xx * b.xx + a.xy * b.xy + a.xz * b.xz;
  const T ab22 = a.xy * b.xy + a.yy * b.yy + a.yz * b.yz;
  const T ab33 = a.xz * b.xz + a.yz * b.yz + a.zz * b.zz;
  const T ab12 = a.xx * b.xy + a.xy * b.yy + a.xz * b.yz;
  const T ab21 = a.xy * b.xx + a.yy * b.xy + a.yz * b.xz;
  const T ab13 = a.xx * b.xz + a.xy * b.yz + a.xz * b.zz;
  const T ab31 = a.xz * b.xx + a.yz * b.xy + a.zz * b.xz;
  const T ab23 = a.xy * b.xz + a.yy * b.yz + a.yz * b.zz;
  const T ab32 = a.xz * b.xy + a.yz * b.yy + a.zz * b.yz;
  return {ab11, ab22, ab33, T(0.5) * (ab12 + ab21), T(0.5) * (ab13 + ab31), T(0.5) * (ab23 + ab32)};
}

/// W A - A W for antisymmetric W and symmetric A (the result is symmetric).
template <class T>
inline Sym3<T> spin_commutator(const Spin<T>& w, const Sym3<T>& a) {
  // W = [[0,w12,w13],[-w12,0,w23],[-w13,-w23,0]]; C = W A - A W = W A + (W A)^T
  const T wa11 = w.w12 * a.xy + w.w13 * a.xz;
  const T wa12 = w.w12 * a.yy + w.w13 * a.yz;
  const T wa13 = w.w12 * a.yz + w.w13 * a.zz;
  const T wa21 = -w.w12 * a.xx + w.w23 * a.xz;
  const T wa22 = -w.w12 * a.xy + w.w23 * a.yz;
  const T wa23 = -w.w12 * a.xz + w.w23 * a.zz;
  const T wa31 = -w.w13 * a.xx - w.w23 * a.xy;
  const T wa32 = -w.w13 * a.xy - w.w23 * a.yy;
  const T wa33 = -w.w13 * a.xz - w.w23 * a.yz;
  return {T(2) * wa11, T(2) * wa22, T(2) * wa33, wa12 + wa21, wa13 + wa31, wa23 + wa32};
}

/// Symmetric and antisymmetric parts of a velocity gradient: D = (L + L^T)/2, W = (L - L^T)/2.
template <class T>
inline void split_velocity_gradient(const Mat3<T>& l, Sym3<T>& d, Spin<T>& w) {
  d = {l.m[0][0], l.m[1][1], l.m[2][2], T(0.5) * (l.m[0][1] + l.m[1][0]),
       T(0.5) * (l.m[0][2] + l.m[2][0]), T(0.5) * (l.m[1][2] + l.m[2][1])};
  w = {T(0.5) * (l.m[0][1] - l.m[1][0]), T(0.5) * (l.m[0][2] - l.m[2][0]),
       T(0.5) * (l.m[1][2] - l.m[2][1])};
}

template <class T>
inline T det(const Sym3<T>& a) {
  return a.xx * (a.yy * a.zz - a.yz * a.yz) - a.xy * (a.xy * a.zz - a.yz * a.xz) +
         a.xz * (a.xy * a.yz - a.yy * a.xz);
}

template <class T>
inline T det(const Mat3<T>& a) {
  return a.m[0][0] * (a.m[1][1] * a.m[2][2] - a.m[1][2] * a.m[2][1]) -
         a.m[0][1] * (a.m[1][0] * a.m[2][2] - a.m[1][2] * a.m[2][0]) +
         a.m[0][2] * (a.m[1][0] * a.m[2][1] - a.m[1][1] * a.m[2][0]);
}

}  // namespace lamiflow
