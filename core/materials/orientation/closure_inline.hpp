#pragma once
/// \file closure_inline.hpp
/// Branch-free, allocation-free closures and orientation rates for the element kernel.
///
/// Everything here is templated on the scalar T (double, float, SIMD lanes, dual numbers)
/// and contains no branch, so the solver can call it per element inside `#pragma omp simd`
/// loops (STYLE.md sections 3 and 4). orientation.cpp calls these same functions for the
/// linear, quadratic and hybrid closures, so there is one implementation of each.
///
/// Notation (seed paper, Eq. (9)): A is the second-order orientation tensor, A4 its
/// fourth-order counterpart given by a closure, D the rate of deformation and W the spin.
/// `X_contract(A, D)` returns the symmetric tensor A4:D (components A_ijkl D_kl);
/// `X_double_contract(A, D)` returns the scalar D:A4:D used by Eq. (14).
#include "core/tensor.hpp"

namespace lamiflow::orientation {

/// Quadratic closure A4 = A A (Advani & Tucker 1987; the seed paper's choice, Sec. 3.1):
/// A4:D = (A:D) A.
template <class T>
inline Sym3<T> quadratic_contract(const Sym3<T>& A, const Sym3<T>& D) {
  return ddot(A, D) * A;
}

/// D:A4:D for the quadratic closure, (A:D)^2.
template <class T>
inline T quadratic_double_contract(const Sym3<T>& A, const Sym3<T>& D) {
  const T ad = ddot(A, D);
  return ad * ad;
}

/// Linear closure (Hand 1962; Advani & Tucker 1987), exact for isotropic states:
///   A4 = -1/35 (d_ij d_kl + d_ik d_jl + d_il d_jk)
///        + 1/7 (A_ij d_kl + A_ik d_jl + A_il d_jk + A_kl d_ij + A_jl d_ik + A_jk d_il),
/// which contracts to A4:D = -(tr D I + 2 D)/35 + (tr D A + (A:D) I + 2 (A D + D A))/7.
template <class T>
inline Sym3<T> linear_contract(const Sym3<T>& A, const Sym3<T>& D) {
  const T trd = trace(D);
  const T ad = ddot(A, D);
  const Sym3<T> iso = trd * identity_sym<T>() + T(2) * D;
  const Sym3<T> lin = trd * A + ad * identity_sym<T>() + T(4) * sym_product(A, D);
  return (T(1) / T(7)) * lin - (T(1) / T(35)) * iso;
}

/// D:A4:D for the linear closure.
template <class T>
inline T linear_double_contract(const Sym3<T>& A, const Sym3<T>& D) {
  return ddot(linear_contract(A, D), D);
}

/// Hybrid closure (Advani & Tucker 1987): (1 - f) linear + f quadratic with
/// f = 1 - 27 det A, so f = 0 at the isotropic state and f = 1 at any planar or uniaxial
/// state (det A = 0).
template <class T>
inline Sym3<T> hybrid_contract(const Sym3<T>& A, const Sym3<T>& D) {
  const T one_minus_f = T(27) * det(A);
  const T f = T(1) - one_minus_f;
  return one_minus_f * linear_contract(A, D) + f * quadratic_contract(A, D);
}

/// D:A4:D for the hybrid closure.
template <class T>
inline T hybrid_double_contract(const Sym3<T>& A, const Sym3<T>& D) {
  return ddot(hybrid_contract(A, D), D);
}

/// Right-hand side of Eq. (9) of the seed paper for a given A4:D:
///   dA/dt = W A - A W + xi (D A + A D - 2 A4:D).
template <class T>
inline Sym3<T> jeffery_rate(const Sym3<T>& A, const Sym3<T>& D, const Spin<T>& W, T xi,
                            const Sym3<T>& a4_d) {
  return spin_commutator(W, A) + (T(2) * xi) * (sym_product(D, A) - a4_d);
}

/// Eq. (9) of the seed paper with the quadratic closure (the seed's A4 = A A).
template <class T>
inline Sym3<T> jeffery_rate_quadratic(const Sym3<T>& A, const Sym3<T>& D, const Spin<T>& W,
                                      T xi) {
  return jeffery_rate(A, D, W, xi, quadratic_contract(A, D));
}

/// Folgar-Tucker rotary diffusion 2 C_I gdot (I - 3 A), gdot = sqrt(2 D:D)
/// (Folgar & Tucker 1984); added to Eq. (9) for the folgar-tucker and rsc models.
template <class T>
inline Sym3<T> folgar_tucker_diffusion(const Sym3<T>& A, const Sym3<T>& D, T C_I) {
  using std::sqrt;
  const T gdot = sqrt(T(2) * ddot(D, D));
  return (T(2) * C_I * gdot) * (identity_sym<T>() - T(3) * A);
}

}  // namespace lamiflow::orientation
