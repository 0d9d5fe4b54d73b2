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

/// Loop-invariant inputs of one suspension chunk, copied by value into the chunk function so
/// that the compiler sees plain local scalars and pointers (members read through the
/// caller's references would be re-loaded per element and block the vectorisation).
struct SuspensionCoeffs {
  double eta_E, eta_S, xi;  ///< Eqs. (11)-(14) and (9)
  double vmod;              ///< viscous modulus bound for the stable step
  double chg;               ///< hourglass viscosity factor, 8/3 of the case's coefficient
};

/// One element of a batch: kinematics (A2.1), viscosity (Eqs. 11-14), orientation (Eq. 9),
/// penalty pressure (Eqs. 17, 19), viscous hourglass and nodal forces into lane l of the batch.
/// A function of its own (always inlined into the SIMD loop) so that its local arrays and
/// small tensors are ordinary locals: declared inside an `omp simd` body and passed by
/// reference they would become per-lane "simd arrays" in memory, which GCC 12 cannot
/// vectorise (strided scatter stores).
template <bool TENSOR, bool ADAPTIVE, bool FAST>
[[gnu::always_inline]] inline void suspension_element(const StepIn& in, const SuspensionParams& mp,
                                                      const SuspensionCoeffs& k,
                                                      const SuspensionData& d, std::size_t e,
                                                      int l, Batch& b, BatchSums& s) {
  const double dt = in.dt;
  const std::int32_t* c = in.conn + 8 * e;
  double x[8], y[8], z[8], vx[8], vy[8], vz[8], xm[8], ym[8], zm[8];
#pragma GCC unroll 8
  for (int a = 0; a < 8; ++a) {
    x[a] = in.x[c[a]];
    y[a] = in.y[c[a]];
    z[a] = in.z[c[a]];
    vx[a] = in.vx[c[a]];
    vy[a] = in.vy[c[a]];
    vz[a] = in.vz[c[a]];
    xm[a] = x[a] - 0.5 * dt * vx[a];
    ym[a] = y[a] - 0.5 * dt * vy[a];
    zm[a] = z[a] - 0.5 * dt * vz[a];
  }
  // Velocity gradient at the mid-step configuration, L = (dv/dxi)(dx/dxi)^-1 (A2.1).
  const Mat3<double> gv = hex8::parametric_gradient(vx, vy, vz);
  const Mat3<double> jm = hex8::parametric_gradient(xm, ym, zm);
  const double detm = det(jm);
  const Mat3<double> lgrad = hex8::matmul(gv, hex8::inverse(jm, detm));
  Sym3<double> dfull;
  Spin<double> w;
  split_velocity_gradient(lgrad, dfull, w);
  const double trd = trace(dfull);
  const Sym3<double> dd = dev(dfull);
  // End-of-step configuration: volume, J = V / V0, gradients for the nodal forces.
  const Mat3<double> je = hex8::parametric_gradient(x, y, z);
  const double dete = det(je);
  const double vol = 8.0 * dete;
  const double jac = vol / d.V0[e];
  const Mat3<double> jinv = hex8::inverse(je, dete);
  const double amax = std::sqrt(hex8::max_face_area_sq(x, y, z));
  const double lc = vol / amax;
  // Orientation and viscosity.
  const Sym3<double> A{d.A[0][e], d.A[1][e], d.A[2][e], d.A[3][e], d.A[4][e], d.A[5][e]};
  const double ad = ddot(A, dd);
  const double dsq = ddot(dd, dd);
  Sym3<double> tau;
  double eta;
  Sym3<double> a4d;
  if constexpr (FAST) {
    a4d = ad * A;  // quadratic closure: A4:D = (A:D) A
  } else {
    a4d = orientation::contract_closure(mp.orientation.closure, A, dd);
  }
  if constexpr (TENSOR) {
    // Eq. (11) applied to the trace-free D.
    tau = tensor_viscous_stress(k.eta_E, k.eta_S, a4d, ad, dd);
    eta = ddot(tau, dd) / (2.0 * (dsq > 1e-300 ? dsq : 1e-300));
    eta = dsq > 1e-300 ? eta : k.eta_S;
  } else {
    // Eq. (14): eta = eta_S + (eta_E - 3 eta_S) D:A4:D / (2 D:D).
    eta = iiso_viscosity(k.eta_E, k.eta_S, ddot(a4d, dd), dsq);
    tau = (2.0 * eta) * dd;  // Eq. (12)
  }
  // Orientation update, Eq. (9), explicit as in A2.1, then trace renormalisation.
  Sym3<double> an;
  if constexpr (FAST) {
    const Sym3<double> adot = orientation::jeffery_rate_quadratic(A, dd, w, k.xi);
    an = A + dt * adot;
    an = (1.0 / trace(an)) * an;
  } else {
    an = orientation::advance(mp.orientation, A, dd, w, dt, mp.scheme, 1);
  }
  // Penalty pressure, Eq. (17), and bulk viscosity (compression only).
  double kap = d.kappa[e];
  const double rho = d.rho[e];
  const double cw = std::sqrt(kap / rho);
  // Conditional values are computed unconditionally and then selected: with AVX2 and the
  // default -ftrapping-math, GCC will not if-convert arithmetic under a condition.
  const double q_comp = rho * lc * (in.q2 * lc * trd * trd - in.q1 * cw * trd);
  const double q = trd < 0.0 ? q_comp : 0.0;
  const double ppen = -kap * (jac - 1.0);
  if constexpr (ADAPTIVE) {
    // Eq. (19), lagged by one increment: kappa from this step's tau and J for the next.
    const double jm1 = jac - 1.0;
    const double knew = -0.5 * (tau.xx + tau.zz) / (jm1 < -1e-12 ? jm1 : -1e-12);
    kap = jm1 < -1e-12 ? (knew > 0.0 ? knew : kap) : kap;
    d.kappa[e] = kap;
  }
  const double ptot = ppen + q;
  const Sym3<double> sig{tau.xx - ptot, tau.yy - ptot, tau.zz - ptot, tau.xy, tau.xz, tau.yz};
  // Nodal forces: P = V sigma J^-T, viscous hourglass with the current gamma vectors.
  Mat3<double> pm = hex8::sym_matmul_bt(sig, jinv);
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) pm.m[i][j] *= vol;
  double hx[4][3], hv[4][3], cc[4][3], r[4][3];
  hex8::hourglass_moments(x, y, z, hx);
  hex8::hourglass_moments(vx, vy, vz, hv);
  hex8::hourglass_c(jinv, hx, cc);
  const double nu = k.chg * eta * std::sqrt(amax);
  double hg_pow = 0.0;
#pragma GCC unroll 4
  for (int al = 0; al < 4; ++al) {
#pragma GCC unroll 3
    for (int i = 0; i < 3; ++i) {
      const double qa = 0.125 * (hv[al][i] - (gv.m[i][0] * cc[al][0] + gv.m[i][1] * cc[al][1] + gv.m[i][2] * cc[al][2]));
      hg_pow += nu * qa * qa;
      r[al][i] = 0.125 * nu * qa;
    }
  }
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j)
      pm.m[i][j] -= r[0][i] * cc[0][j] + r[1][i] * cc[1][j] + r[2][i] * cc[2][j] + r[3][i] * cc[3][j];
  double fxl[8], fyl[8], fzl[8];
  hex8::assemble_forces(pm, r, fxl, fyl, fzl);
  double pw = 0.0;
#pragma GCC unroll 8
  for (int a = 0; a < 8; ++a) {
    b.f[3 * a][l] = fxl[a];
    b.f[3 * a + 1][l] = fyl[a];
    b.f[3 * a + 2][l] = fzl[a];
    pw -= fxl[a] * vx[a] + fyl[a] * vy[a] + fzl[a] * vz[a];
  }
  s.p_int[l] = pw;
  s.p_visc[l] = (ddot(tau, dd) - q * trd) * vol;
  s.p_hg[l] = hg_pow;
  // Stable step (README "Time step"): P-wave modulus kappa, viscous modulus E_v.
  const double ev_comp = rho * lc * (in.q1 * cw - 2.0 * in.q2 * lc * trd);
  const double ev = k.vmod + (trd < 0.0 ? ev_comp : 0.0);
  const double lc2 = lc * lc;
  const double w2 = 4.0 * kap / (rho * lc2);
  const double lam = 4.0 * ev / (rho * lc2);
  d.dte[e] = 4.0 / (lam + std::sqrt(lam * lam + 4.0 * w2));
  // Admissibility of A: symmetric by storage, unit trace above; PSD via principal minors.
  const double m2xy = an.xx * an.yy - an.xy * an.xy, m2xz = an.xx * an.zz - an.xz * an.xz;
  const double m2yz = an.yy * an.zz - an.yz * an.yz;
  const double m2 = min3(m2xy, m2xz, m2yz);
  const double m1 = min3(an.xx, an.yy, an.zz);
  const double m3 = det(an);
  // Nested selects, not && or &: GCC 12 does not vectorise this loop with masks combined
  // from several comparisons. bad = 1: inverted or non-finite; 2: A not PSD; 0: fine.
  const double not_psd = m1 >= -1e-14 ? (m2 >= -1e-14 ? (m3 >= -1e-16 ? 0.0 : 2.0) : 2.0) : 2.0;
  b.bad[l] = dete > 0.0 ? (detm > 0.0 ? (std::isfinite(pw) ? not_psd : 1.0) : 1.0) : 1.0;
  d.A[0][e] = an.xx;
  d.A[1][e] = an.yy;
  d.A[2][e] = an.zz;
  d.A[3][e] = an.xy;
  d.A[4][e] = an.xz;
  d.A[5][e] = an.yz;
  s.vol_err[l] = std::abs(jac - 1.0);
  const double e_pen = 0.5 * kap * (jac - 1.0) * (jac - 1.0) * d.V0[e];
  s.e_stored[l] = in.energy ? e_pen : 0.0;
  if (in.store) {
    d.sig[0][e] = sig.xx;
    d.sig[1][e] = sig.yy;
    d.sig[2][e] = sig.zz;
    d.sig[3][e] = sig.xy;
    d.sig[4][e] = sig.xz;
    d.sig[5][e] = sig.yz;
    d.p[e] = ptot;
    d.jac[e] = jac;
    d.eta[e] = eta;
  }
}

template <bool TENSOR, bool ADAPTIVE, bool FAST>
void suspension_chunk(const StepIn& in_, const SuspensionParams& mp, const SuspensionData& d_,
                      std::size_t e_begin, std::size_t e_end, double* fx, double* fy, double* fz,
                      double& p_int, double& p_visc, double& p_hg, double& e_stored,
                      double& max_vol_err, long& bad_elem) {
  const StepIn in = in_;
  const SuspensionData d = d_;
  const SuspensionCoeffs k{mp.eta_E, mp.eta_S, mp.orientation.xi, viscous_modulus_bound(mp),
                           mp.hourglass * (8.0 / 3.0)};
  Batch b;
  BatchSums s;
  for (std::size_t e0 = e_begin; e0 < e_end; e0 += NB) {
    const int nb = static_cast<int>(std::min<std::size_t>(NB, e_end - e0));
#pragma omp simd
    for (int l = 0; l < nb; ++l)
      suspension_element<TENSOR, ADAPTIVE, FAST>(in, mp, k, d, e0 + l, l, b, s);
    for (int l = 0; l < nb; ++l) {
      if (b.bad[l] == 1.0 && bad_elem < 0) bad_elem = static_cast<long>(e0 + l);
      if (b.bad[l] == 2.0) {
        const std::size_t e = e0 + l;
        const Sym3<double> a{d.A[0][e], d.A[1][e], d.A[2][e], d.A[3][e], d.A[4][e], d.A[5][e]};
        const Sym3<double> pa = orientation::project_admissible(a);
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

}  // namespace lamiflow::kernel
