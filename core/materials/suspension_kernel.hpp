#pragma once
/// \file suspension_kernel.hpp
/// Element kernel of the LFT suspension. Seed Eqs. (9), (11)-(14), (16), (17), (19); A2.1 for
/// the kinematics (L, D, W at the mid-step configuration).
#include <cmath>

#include "core/element/hex8.hpp"
#include "core/element/kernel_common.hpp"
#include "core/materials/orientation/closure_inline.hpp"
#include "core/materials/suspension.hpp"

namespace lamiflow::kernel {

struct SuspensionData {
  double* A[6];
  double* kappa;
  double* dte;
  const double* V0;
  const double* rho;
  double* sig[6];
  double* p;
  double* jac;
  double* eta;
};

inline namespace LAMIFLOW_ISA {

/// Loop-invariant coefficients of one suspension chunk.
struct SuspensionCoeffs {
  double eta_E, eta_S, xi;  ///< Eqs. (11)-(14) and (9)
  double vmod;              ///< viscous modulus bound for the stable step (any orientation)
  bool quadratic;           ///< quadratic closure: the stable step uses viscous_modulus(A)
  double chg;               ///< hourglass viscosity factor: viscous: 8/3 of the case's coefficient; physical: the coefficient
  bool physical;            ///< HourglassModel::physical
};

/// Minimum of three values in the order of std::min({a, b, c}) (a NaN in a wins).
inline Pack min3(Pack a, Pack b, Pack c) {
  const Pack ab = select(b < a, b, a);
  return select(c < ab, c, ab);
}

/// Coefficient of the physical hourglass viscosity of mode al (xi eta, eta zeta, zeta xi,
/// xi eta zeta) along the element axis m, in units of eta V (il2: 1 / L_m^2); see the
/// physical branch of suspension_pack.
template <class T>
[[gnu::always_inline]] inline T physical_hourglass_coef(int al, int m, const T (&il2)[3]) {
  constexpr int MI[3] = {0, 1, 2}, MJ[3] = {1, 2, 0};
  if (al < 3) {
    const int i = MI[al], j = MJ[al];
    return (m == i || m == j) ? T(4.0) * il2[m] : T(4.0 / 3.0) * (il2[i] + il2[j]);
  }
  return T(4.0 / 9.0) * (T(2.0) * il2[m] + il2[0] + il2[1] + il2[2]);
}

/// Stable-step bound of the physical hourglass viscosity, exact for the forces of
/// suspension_pack. Its damping matrix is sum_m sum_alpha (k_alpha,m / 64) (gamma_alpha (x) R_m)
/// (gamma_alpha (x) R_m)^T with k = chg eta V coef and gamma_alpha = h_alpha - (g . c_alpha), whose
/// Gram matrix is 8 I + c c^T / 8 (h orthogonal to the linear patterns, sum g g^T = I / 8). So
/// with the lumped mass rho V / 8 the largest rate is
///   chg eta / rho * max_m [max_alpha coef_alpha,m + sum_alpha coef_alpha,m |c_alpha|^2 / 64],
/// kc below (times chg eta / rho); the distortion term |c|^2 / 64 reaches 1 to 80 in the drawn
/// charge's elements. The gamma vectors are not orthogonal to the linear patterns that the
/// centroid gradient g J^-1 acts on (the cosine of the largest principal angle between the two
/// spans is at most s / (64 + s), s = sum |c_alpha|^2, returned as cos2), so the element's rate is
/// combined_modulus of the two, between their maximum (c = 0) and their sum. il2: 1 / L_m^2;
/// cc: the kernel's c^alpha = J^-1 (h^alpha . x). kin: the rate of the xi eta mode along the
/// in-plane axes (selective mass), in the same units as kc.
template <class T>
[[gnu::always_inline]] inline void physical_hourglass_bound(const T (&il2)[3], const T (&cc)[4][3], T& kc, T& kin,
                                                            T& cos2) {
  T c2[4];
#pragma GCC unroll 4
  for (int al = 0; al < 4; ++al) c2[al] = (1.0 / 64.0) * (cc[al][0] * cc[al][0] + cc[al][1] * cc[al][1] + cc[al][2] * cc[al][2]);
  kc = T(0.0);
#pragma GCC unroll 3
  for (int m = 0; m < 3; ++m) {
    T cmax = T(0.0), csum = T(0.0);
#pragma GCC unroll 4
    for (int al = 0; al < 4; ++al) {
      const T coef = physical_hourglass_coef(al, m, il2);
      cmax = larger(cmax, coef);
      csum += coef * c2[al];
    }
    kc = larger(kc, cmax + csum);
  }
  kin = T(4.0) * larger(il2[0], il2[1]) * (T(1.0) + c2[0]);
  const T s = T(64.0) * (c2[0] + c2[1] + c2[2] + c2[3]);
  cos2 = s / (T(64.0) + s);
}

/// Largest eigenvalue of a P_A + b P_B for two subspaces whose largest principal-angle cosine
/// squared is cos2: the rate of two damping matrices with the rates a and b on those spans
/// (a P_A >= A), max(a, b) for orthogonal spans, a + b for cos2 = 1.
template <class T>
[[gnu::always_inline]] inline T combined_modulus(T a, T b, T cos2) {
  using std::sqrt;
  const T h = 0.5 * (a - b);
  return 0.5 * (a + b) + sqrt(h * h + cos2 * a * b);
}

/// One pack of n <= W elements e .. e+n, lanes l .. l+n of the batch: kinematics (A2.1),
/// viscosity (Eqs. 11-14), orientation (Eq. 9), penalty pressure (Eqs. 17, 19), viscous
/// hourglass and nodal forces. Written with P = Pack, lane i being element e + i; the scalar
/// laws of tensor.hpp, hex8.hpp and closure_inline.hpp are instantiated with P, the laws that
/// exist for double only (general closures) run lane by lane.
template <bool TENSOR, bool ADAPTIVE, bool FAST>
inline void suspension_pack(const StepIn& in, const SuspensionParams& mp, const SuspensionCoeffs& k,
                            const SuspensionData& d, std::size_t e, int n, int l, Batch& b,
                            BatchSums& s) {
  using P = Pack;
  const P dt = in.dt;
  P x[8], y[8], z[8], vx[8], vy[8], vz[8];
  gather_nodes(in, e, n, x, y, z, vx, vy, vz);
  // Parametric gradients and hourglass moments of x (end of step) and v.
  Mat3<P> je, gv;
  P hx[4][3], hv[4][3];
  hex8::gradient_and_moments(x, y, z, je, hx);
  hex8::gradient_and_moments(vx, vy, vz, gv, hv);
  // Largest face (characteristic length V / A_max) while the nodal coordinates are at hand:
  // the nodal fields are not used after this point (GCC does not reorder for register
  // pressure on x86, so the order of the source decides how much is spilled).
  P aside;
  const P amax = sqrt(hex8::max_face_area_sq(x, y, z, aside));
  // Velocity gradient at the mid-step configuration, L = (dv/dxi)(dx/dxi)^-1 (A2.1), with
  // dx/dxi at mid-step = J - dt/2 dv/dxi (the gradient is linear in the nodal positions).
  Mat3<P> jm;
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) jm.m[i][j] = je.m[i][j] - 0.5 * dt * gv.m[i][j];
  const P detm = det(jm);
  const Mat3<P> lgrad = hex8::matmul(gv, hex8::inverse(jm, detm));
  Sym3<P> dfull;
  Spin<P> w;
  split_velocity_gradient(lgrad, dfull, w);
  const P trd = trace(dfull);
  const Sym3<P> dd = dev(dfull);
  // End-of-step configuration: volume, J = V / V0, gradients for the nodal forces.
  const P dete = det(je);
  const P vol = 8.0 * dete;
  const P V0 = load(d.V0 + e, n);
  const P jac = vol / V0;
  const Mat3<P> jinv = hex8::inverse(je, dete);
  const P lc = vol / amax;
  // Orientation and viscosity.
  const Sym3<P> A{load(d.A[0] + e, n), load(d.A[1] + e, n), load(d.A[2] + e, n),
                  load(d.A[3] + e, n), load(d.A[4] + e, n), load(d.A[5] + e, n)};
  const P ad = ddot(A, dd);
  const P dsq = ddot(dd, dd);
  Sym3<P> tau;
  P eta;
  Sym3<P> a4d;
  if constexpr (FAST) {
    a4d = ad * A;  // quadratic closure: A4:D = (A:D) A
  } else {
    for (int i = 0; i < W; ++i)
      set_lane(a4d, i, orientation::contract_closure(mp.orientation.closure, lane(A, i), lane(dd, i)));
  }
  if constexpr (TENSOR) {
    // Eq. (11) applied to the trace-free D.
    tau = tensor_viscous_stress(P(k.eta_E), P(k.eta_S), a4d, ad, dd);
    eta = ddot(tau, dd) / (2.0 * larger(dsq, 1e-300));
    eta = select(dsq > 1e-300, eta, k.eta_S);
  } else {
    // Eq. (14): eta = eta_S + (eta_E - 3 eta_S) D:A4:D / (2 D:D).
    // In the lanes: the guarded quotient of iiso_viscosity, with max(D:D, tiny) for its test
    // (the same operations in the same order, so the same values).
    eta = P(k.eta_S) + P(k.eta_E - 3.0 * k.eta_S) * ddot(a4d, dd) / (2.0 * larger(dsq, P(1e-300)));
    tau = (2.0 * eta) * dd;  // Eq. (12)
  }
  // Orientation update, Eq. (9), explicit as in A2.1, then trace renormalisation; over the
  // accumulated time dto on every time.orientation_interval-th step (D, W of this step), A
  // kept in between (StepIn::dt_orient).
  const double dto = in.dt_orient < 0.0 ? in.dt : in.dt_orient;
  Sym3<P> an = A;
  if (dto > 0.0) {
    if constexpr (FAST) {
      const Sym3<P> adot = orientation::jeffery_rate_quadratic(A, dd, w, P(k.xi));
      an = A + P(dto) * adot;
      an = (1.0 / trace(an)) * an;
    } else {
      for (int i = 0; i < W; ++i)
        set_lane(an, i, orientation::advance(mp.orientation, lane(A, i), lane(dd, i), lane(w, i), dto,
                                             mp.scheme, 1));
    }
  }
  // Penalty pressure, Eq. (17), and bulk viscosity (compression only).
  P kap = load(d.kappa + e, n);
  const P rho = load(d.rho + e, n);
  const P cw = sqrt(kap / rho);
  const P q = select(trd < 0.0, rho * lc * (in.q2 * lc * trd * trd - in.q1 * cw * trd), 0.0);
  const P ppen = -kap * (jac - 1.0);
  if constexpr (ADAPTIVE) {
    // Eq. (19), lagged by one increment: kappa from this step's tau and J for the next.
    const P jm1 = jac - 1.0;
    const P knew = -0.5 * (tau.xx + tau.zz) / smaller(jm1, -1e-12);
    kap = select(jm1 < -1e-12, select(knew > 0.0, knew, kap), kap);
    store(d.kappa + e, kap, n);
  }
  const P ptot = ppen + q;
  const Sym3<P> sig{tau.xx - ptot, tau.yy - ptot, tau.zz - ptot, tau.xy, tau.xz, tau.yz};
  // Nodal forces: P = V sigma J^-T, viscous hourglass with the current gamma vectors.
  Mat3<P> pm = hex8::sym_matmul_bt(sig, jinv);
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) pm.m[i][j] *= vol;
  P cc[4][3], r[4][3];
  hex8::hourglass_c(jinv, hx, cc);
  P hg_pow = 0.0;
  P hg_ev = 0.0;  // viscous modulus of the stiffest hourglass mode, for the stable step
  P hg_in = 0.0;  // selective mass: nu / V of the in-plane (xi eta) mode
  P hg_cos2 = 0.0;  // physical: squared cosine between the hourglass and the linear patterns
  if (k.physical) {
    // Physical hourglass viscosity in the co-rotated frame R of the current element (columns:
    // the parametric directions xi_m orthonormalised; L_m = 2 |dx/dxi_m|), the viscous
    // analogue of the woven layer's stiffness (setup.cpp): per mode alpha = xi_i xi_j and
    // local axis m the dissipation of the trilinear velocity mode without its parasitic shear,
    //   m == i or j (bending, or a thickness change that varies in-plane): 4/3 (3 eta) V / L_m^2,
    //   otherwise (twist):                            4/3 eta V (1 / L_i^2 + 1 / L_j^2),
    //   mode xi eta zeta: 4/9 eta V (3 / L_m^2 + sum_{i != m} 1 / L_i^2),
    // with 3 eta the extensional (Trouton) viscosity of the incompressible fluid. Unlike
    // eta sqrt(A_max), this resists the thin layer's through-thickness zig-zag modes as a
    // fully integrated element would, (L_in-plane / h)^2 more than the in-plane ones.
    const Mat3<P> R = gram_schmidt(je);
    P il2[3];
#pragma GCC unroll 3
    for (int m = 0; m < 3; ++m)
      il2[m] = 0.25 / (je.m[0][m] * je.m[0][m] + je.m[1][m] * je.m[1][m] + je.m[2][m] * je.m[2][m]);
    const P cv = k.chg * eta * vol;
#pragma GCC unroll 4
    for (int al = 0; al < 4; ++al) {
      P Q[3];
#pragma GCC unroll 3
      for (int i = 0; i < 3; ++i)
        Q[i] = 0.125 * (hv[al][i] - (gv.m[i][0] * cc[al][0] + gv.m[i][1] * cc[al][1] + gv.m[i][2] * cc[al][2]));
      P floc[3];
#pragma GCC unroll 3
      for (int m = 0; m < 3; ++m) {
        const P coef = physical_hourglass_coef(al, m, il2);
        const P ql = R.m[0][m] * Q[0] + R.m[1][m] * Q[1] + R.m[2][m] * Q[2];
        floc[m] = cv * coef * ql;
        hg_pow += floc[m] * ql;
      }
#pragma GCC unroll 3
      for (int i = 0; i < 3; ++i) r[al][i] = 0.125 * (R.m[i][0] * floc[0] + R.m[i][1] * floc[1] + R.m[i][2] * floc[2]);
    }
    // Stable step: the rate of the stiffest hourglass pattern, chg eta kc / rho
    // (physical_hourglass_bound, exact for these forces, including the element's distortion
    // through c), is the rate 4 E / (rho lc^2) of E = chg eta kc lc^2 / 4; eta bounded by the
    // element's viscous modulus (vmod = 1.25 * 4/3 eta_max, below). The hourglass patterns are
    // orthogonal to the linear ones only in a parallelepiped (c = 0): in general the element's
    // rate lies between the larger of the two and their sum (combined_modulus, below).
    P kc, kin;
    physical_hourglass_bound(il2, cc, kc, kin, hg_cos2);
    hg_ev = (0.25 * k.chg) * kc;                          // times 0.6 vmod lc^2 below
    hg_in = k.chg * kin;                                  // times 0.6 vmod below: C / V of the xi eta mode
  } else {
    const P nu = k.chg * eta * sqrt(amax);
#pragma GCC unroll 4
    for (int al = 0; al < 4; ++al) {
#pragma GCC unroll 3
      for (int i = 0; i < 3; ++i) {
        const P qa = 0.125 * (hv[al][i] - (gv.m[i][0] * cc[al][0] + gv.m[i][1] * cc[al][1] + gv.m[i][2] * cc[al][2]));
        hg_pow += nu * qa * qa;
        r[al][i] = 0.125 * nu * qa;
      }
    }
    hg_in = nu / vol;
  }
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j)
      pm.m[i][j] -= r[0][i] * cc[0][j] + r[1][i] * cc[1][j] + r[2][i] * cc[2][j] + r[3][i] * cc[3][j];
  P fxl[8], fyl[8], fzl[8];
  hex8::assemble_forces(pm, r, fxl, fyl, fzl);
#pragma GCC unroll 8
  for (int a = 0; a < 8; ++a) {
    store(&b.f[3 * a][l], fxl[a], W);
    store(&b.f[3 * a + 1][l], fyl[a], W);
    store(&b.f[3 * a + 2][l], fzl[a], W);
  }
  // Internal power -sum_a f_a . v_a = P : dv/dxi + sum_alpha r^alpha . (h^alpha . v), the same
  // sum by the orthogonality of the Walsh-Hadamard patterns, without the nodal velocities.
  P pw = 0.0;
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i) {
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) pw += pm.m[i][j] * gv.m[i][j];
#pragma GCC unroll 4
    for (int al = 0; al < 4; ++al) pw += r[al][i] * hv[al][i];
  }
  store(s.p_int + l, pw, W);
  store(s.p_visc + l, (ddot(tau, dd) - q * trd) * vol, W);
  store(s.p_hg + l, hg_pow, W);
  // Stable step (core/README.md "Time step"): P-wave modulus kappa, viscous modulus E_v.
  // The viscous modulus of the orientation this element carries into the next step.
  const P vmod = k.quadratic ? smaller(viscous_modulus_quadratic(mp, an), P(k.vmod)) : P(k.vmod);
  P ev_el = vmod;
  if (k.physical) {
    ev_el = combined_modulus(vmod, 0.6 * vmod * hg_ev * lc * lc, hg_cos2);
    hg_in = 0.6 * vmod * hg_in;
  }
  const P ev = ev_el + select(trd < 0.0, rho * lc * (in.q1 * cw - 2.0 * in.q2 * lc * trd), 0.0);
  store(d.dte + e, pack_stable_dt(in, e, n, kap, ev, rho, lc, vol, aside, hg_in), n);
  // Admissibility of A: symmetric by storage, unit trace above; PSD via principal minors.
  const P m2 = min3(an.xx * an.yy - an.xy * an.xy, an.xx * an.zz - an.xz * an.xz, an.yy * an.zz - an.yz * an.yz);
  const P m1 = min3(an.xx, an.yy, an.zz);
  const P m3 = det(an);
  const Mask psd = (m1 >= -1e-14) & (m2 >= -1e-14) & (m3 >= -1e-16);
  const Mask ok = (dete > 0.0) & (detm > 0.0) & isfinite(pw);
  store(b.bad + l, select(ok, select(psd, 0.0, 2.0), 1.0), W);
  store(d.A[0] + e, an.xx, n);
  store(d.A[1] + e, an.yy, n);
  store(d.A[2] + e, an.zz, n);
  store(d.A[3] + e, an.xy, n);
  store(d.A[4] + e, an.xz, n);
  store(d.A[5] + e, an.yz, n);
  store(s.vol_err + l, abs(jac - 1.0), W);
  store(s.e_stored + l, in.energy ? 0.5 * kap * (jac - 1.0) * (jac - 1.0) * V0 : P(0.0), W);
  if (in.store) {
    store(d.sig[0] + e, sig.xx, n);
    store(d.sig[1] + e, sig.yy, n);
    store(d.sig[2] + e, sig.zz, n);
    store(d.sig[3] + e, sig.xy, n);
    store(d.sig[4] + e, sig.xz, n);
    store(d.sig[5] + e, sig.yz, n);
    store(d.p + e, ptot, n);
    store(d.jac + e, jac, n);
    store(d.eta + e, eta, n);
  }
}

template <bool TENSOR, bool ADAPTIVE, bool FAST>
void suspension_chunk(const StepIn& in, const SuspensionParams& mp, const SuspensionData& d,
                      std::size_t e_begin, std::size_t e_end, double* fx, double* fy, double* fz,
                      double& p_int, double& p_visc, double& p_hg, double& e_stored,
                      double& max_vol_err, long& bad_elem) {
  const SuspensionCoeffs k{mp.eta_E, mp.eta_S, mp.orientation.xi, viscous_modulus_bound(mp),
                           mp.orientation.closure == orientation::Closure::quadratic,
                           mp.hourglass_model == HourglassModel::physical ? mp.hourglass : mp.hourglass * (8.0 / 3.0),
                           mp.hourglass_model == HourglassModel::physical};
  Batch b;
  BatchSums s;
  for (std::size_t e0 = e_begin; e0 < e_end; e0 += NB) {
    const int nb = static_cast<int>(std::min<std::size_t>(NB, e_end - e0));
    for (int l = 0; l < nb; l += W)
      suspension_pack<TENSOR, ADAPTIVE, FAST>(in, mp, k, d, e0 + l, std::min(W, nb - l), l, b, s);
    for (int l = 0; l < nb; ++l) {
      if (b.bad[l] == 1.0 && bad_elem < 0) bad_elem = static_cast<long>(e0 + l);
      if (b.bad[l] == 2.0) {
        const std::size_t e = e0 + l;
        const Sym3<double> a{d.A[0][e], d.A[1][e], d.A[2][e], d.A[3][e], d.A[4][e], d.A[5][e]};
        const Sym3<double> pa = orientation::project_admissible_fast(a);
        d.A[0][e] = pa.xx;
        d.A[1][e] = pa.yy;
        d.A[2][e] = pa.zz;
        d.A[3][e] = pa.xy;
        d.A[4][e] = pa.xz;
        d.A[5][e] = pa.yz;
      }
    }
    scatter(in.conn, e0, nb, b, fx, fy, fz);
    s.add_to(nb, p_int, p_visc, p_hg, e_stored, max_vol_err);
  }
}

}  // namespace LAMIFLOW_ISA
}  // namespace lamiflow::kernel
