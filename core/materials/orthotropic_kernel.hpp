#pragma once
/// \file orthotropic_kernel.hpp
/// Element kernel of the WFT layer: St. Venant-Kirchhoff in material axes with a compression-
/// stable volume term for J < 1, total Lagrangian,
/// with a physically scaled hourglass stiffness in the element's co-rotated parametric frame.
#include <array>
#include <cmath>

#include "core/element/hex8.hpp"
#include "core/element/kernel_common.hpp"
#include "core/materials/orthotropic.hpp"

namespace lamiflow::kernel {

struct OrthotropicData {
  const double* J0inv[9];
  const double* c0[12];
  const double* khg[12];
  double* dte;
  const double* V0;
  const double* rho;
  double* sig[6];
  double* p;
  double* jac;
  double* eta;
};

inline namespace LAMIFLOW_ISA {

/// One pack of n <= W woven elements e .. e+n (lanes l .. l+n of the batch): total-Lagrangian
/// St. Venant-Kirchhoff in material axes (S = C : E, C rotated to the element's reference
/// frame once), bulk viscosity, co-rotated physical hourglass stiffness, nodal forces. The
/// operations of the former scalar loop, on P = Pack (lane i = element e + i).
inline void orthotropic_pack(const StepIn& in, const std::array<double, 36>& C, double mwave, const OrthotropicData& d,
                             std::size_t e, int n, int l, Batch& b, BatchSums& s) {
  using P = Pack;
  P x[8], y[8], z[8], vx[8], vy[8], vz[8];
  gather_nodes(in, e, n, x, y, z, vx, vy, vz);
  Mat3<P> je;
  P hx[4][3];
  hex8::gradient_and_moments(x, y, z, je, hx);
  const Mat3<P> gv = hex8::parametric_gradient(vx, vy, vz);
  P aside;
  const P amax = sqrt(hex8::max_face_area_sq(x, y, z, aside));
  const P dete = det(je);
  const P vol = 8.0 * dete;
  const P v0 = load(d.V0 + e, n);
  const P jac = vol / v0;
  // Compression-stable volumetric term. St. Venant-Kirchhoff's stress under compression peaks
  // at a stretch of 1/sqrt(3) and falls to zero as the element is crushed (the woven layer gave
  // way between a mold edge and the incompressible LFT: core/README.md "WFT orthotropic layer").
  // Added for J < 1 only: W_c = K/2 [(ln J)^2 - (J - 1)^2], sigma_c = W_c'(J) I =
  // K (ln J / J - (J - 1)) I, with K the Voigt bulk modulus of C. W_c is O((J - 1)^3), so the
  // small-strain law (the verification's closed forms) is unchanged to second order, while the
  // pressure grows like K ln J / J as J -> 0, the volumetric response of the Hencky and
  // Simo-Pister laws (Holzapfel, "Nonlinear Solid Mechanics", Sec. 6.5).
  const double kb = (C[0] + C[7] + C[14] + 2.0 * (C[1] + C[2] + C[8])) / 9.0;
  const Mask crushed = jac < 1.0;
  const P jl = larger(jac, P(1e-6));
  const P lnj = log(jl);
  const P pc = select(crushed, kb * (lnj / jl - (jac - 1.0)), 0.0);
  // Its tangent bulk modulus J dp/dJ adds to the wave modulus (stable step, bulk viscosity).
  const P mw = mwave + select(crushed, kb * ((1.0 - lnj) / jl - jl), 0.0);
  Mat3<P> j0i;
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) j0i.m[i][j] = load(d.J0inv[3 * i + j] + e, n);
  const Mat3<P> F = hex8::matmul(je, j0i);
  // Green-Lagrange strain and second Piola-Kirchhoff stress S = C : E (Voigt, engineering shear).
  Sym3<P> E;
  E.xx = 0.5 * (F.m[0][0] * F.m[0][0] + F.m[1][0] * F.m[1][0] + F.m[2][0] * F.m[2][0] - 1.0);
  E.yy = 0.5 * (F.m[0][1] * F.m[0][1] + F.m[1][1] * F.m[1][1] + F.m[2][1] * F.m[2][1] - 1.0);
  E.zz = 0.5 * (F.m[0][2] * F.m[0][2] + F.m[1][2] * F.m[1][2] + F.m[2][2] * F.m[2][2] - 1.0);
  E.xy = 0.5 * (F.m[0][0] * F.m[0][1] + F.m[1][0] * F.m[1][1] + F.m[2][0] * F.m[2][1]);
  E.xz = 0.5 * (F.m[0][0] * F.m[0][2] + F.m[1][0] * F.m[1][2] + F.m[2][0] * F.m[2][2]);
  E.yz = 0.5 * (F.m[0][1] * F.m[0][2] + F.m[1][1] * F.m[1][2] + F.m[2][1] * F.m[2][2]);
  const P ev[6] = {E.xx, E.yy, E.zz, 2.0 * E.xy, 2.0 * E.xz, 2.0 * E.yz};
  P sv[6];
#pragma GCC unroll 6
  for (int i = 0; i < 6; ++i)
    sv[i] = C[6 * i] * ev[0] + C[6 * i + 1] * ev[1] + C[6 * i + 2] * ev[2] + C[6 * i + 3] * ev[3] +
            C[6 * i + 4] * ev[4] + C[6 * i + 5] * ev[5];
  const Sym3<P> S{sv[0], sv[1], sv[2], sv[3], sv[4], sv[5]};
  // Bulk viscosity from the volumetric rate tr(D) = tr(L), L = (dv/dxi) J^-1.
  const Mat3<P> jinv = hex8::inverse(je, dete);
  P trd = 0.0;
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int k = 0; k < 3; ++k) trd += gv.m[i][k] * jinv.m[k][i];
  const P lc = vol / amax;
  const P rho = load(d.rho + e, n);
  const P cw = sqrt(mw / rho);
  const P q = select(trd < 0.0, rho * lc * (in.q2 * lc * trd * trd - in.q1 * cw * trd), 0.0);
  // P = V0 F S J0^-T + (pc - q) V J^-T.
  Mat3<P> fsm;
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i) {
    fsm.m[i][0] = F.m[i][0] * S.xx + F.m[i][1] * S.xy + F.m[i][2] * S.xz;
    fsm.m[i][1] = F.m[i][0] * S.xy + F.m[i][1] * S.yy + F.m[i][2] * S.yz;
    fsm.m[i][2] = F.m[i][0] * S.xz + F.m[i][1] * S.yz + F.m[i][2] * S.zz;
  }
  Mat3<P> pm = hex8::matmul_bt(fsm, j0i);
#pragma GCC unroll 3
  for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
    for (int j = 0; j < 3; ++j) pm.m[i][j] = v0 * pm.m[i][j] + (pc - q) * vol * jinv.m[j][i];
  // Hourglass: total-Lagrangian modes Q^alpha = (h^alpha . x - J c0^alpha) / 8, stiffness per
  // mode and element axis in the co-rotated frame R (objective under rigid rotation).
  P r[4][3];
  const Mat3<P> R = gram_schmidt(je);
  P hg_energy = 0.0;
#pragma GCC unroll 4
  for (int al = 0; al < 4; ++al) {
    const P c0a[3] = {load(d.c0[3 * al] + e, n), load(d.c0[3 * al + 1] + e, n), load(d.c0[3 * al + 2] + e, n)};
    P Q[3];
#pragma GCC unroll 3
    for (int i = 0; i < 3; ++i) Q[i] = 0.125 * (hx[al][i] - (je.m[i][0] * c0a[0] + je.m[i][1] * c0a[1] + je.m[i][2] * c0a[2]));
    P floc[3];
#pragma GCC unroll 3
    for (int k = 0; k < 3; ++k) {
      const P ql = R.m[0][k] * Q[0] + R.m[1][k] * Q[1] + R.m[2][k] * Q[2];
      const P kk = load(d.khg[3 * al + k] + e, n);
      floc[k] = kk * ql;
      hg_energy += 0.5 * kk * ql * ql;
    }
#pragma GCC unroll 3
    for (int i = 0; i < 3; ++i) r[al][i] = 0.125 * (R.m[i][0] * floc[0] + R.m[i][1] * floc[1] + R.m[i][2] * floc[2]);
#pragma GCC unroll 3
    for (int i = 0; i < 3; ++i)
#pragma GCC unroll 3
      for (int k = 0; k < 3; ++k) pm.m[i][k] -= r[al][i] * c0a[k];
  }
  P fxl[8], fyl[8], fzl[8];
  hex8::assemble_forces(pm, r, fxl, fyl, fzl);
  P pw = 0.0;
#pragma GCC unroll 8
  for (int a = 0; a < 8; ++a) {
    store(&b.f[3 * a][l], fxl[a], W);
    store(&b.f[3 * a + 1][l], fyl[a], W);
    store(&b.f[3 * a + 2][l], fzl[a], W);
    pw -= fxl[a] * vx[a] + fyl[a] * vy[a] + fzl[a] * vz[a];
  }
  store(s.p_int + l, pw, W);
  store(s.p_visc + l, -q * trd * vol, W);
  const P evm = select(trd < 0.0, rho * lc * (in.q1 * cw - 2.0 * in.q2 * lc * trd), 0.0);
  store(d.dte + e, pack_stable_dt(in, e, n, mw, evm, rho, lc, vol, aside, P(0.0)), n);
  const Mask ok = (dete > 0.0) & isfinite(pw);
  store(b.bad + l, select(ok, 0.0, 1.0), W);
  store(s.vol_err + l, abs(jac - 1.0), W);
  const P w_c = select(crushed, 0.5 * kb * (lnj * lnj - (jac - 1.0) * (jac - 1.0)), 0.0);
  store(s.e_stored + l, in.energy ? (0.5 * ddot(S, E) + w_c) * v0 : P(0.0), W);
  store(s.p_hg + l, in.energy ? hg_energy : P(0.0), W);  // stored hourglass energy (elastic)
  if (in.store) {
    // Cauchy stress sigma = F S F^T / J + (pc - q) I.
    const Mat3<P> sg = hex8::matmul_bt(fsm, F);
    const P ij = 1.0 / jac;
    const P sxx = sg.m[0][0] * ij + pc - q, syy = sg.m[1][1] * ij + pc - q, szz = sg.m[2][2] * ij + pc - q;
    store(d.sig[0] + e, sxx, n);
    store(d.sig[1] + e, syy, n);
    store(d.sig[2] + e, szz, n);
    store(d.sig[3] + e, 0.5 * (sg.m[0][1] + sg.m[1][0]) * ij, n);
    store(d.sig[4] + e, 0.5 * (sg.m[0][2] + sg.m[2][0]) * ij, n);
    store(d.sig[5] + e, 0.5 * (sg.m[1][2] + sg.m[2][1]) * ij, n);
    store(d.p + e, -(sxx + syy + szz) / 3.0, n);
    store(d.jac + e, jac, n);
    store(d.eta + e, P(0.0), n);
  }
}

inline void orthotropic_chunk(const StepIn& in, const std::array<double, 36>& C, double mwave,
                       const OrthotropicData& d, std::size_t e_begin, std::size_t e_end, double* fx,
                       double* fy, double* fz, double& p_int, double& p_visc, double& e_hg_stored,
                       double& e_stored, double& max_vol_err, long& bad_elem) {
  Batch b;
  BatchSums s;
  for (std::size_t e0 = e_begin; e0 < e_end; e0 += NB) {
    const int nb = static_cast<int>(std::min<std::size_t>(NB, e_end - e0));
    for (int l = 0; l < nb; l += W) orthotropic_pack(in, C, mwave, d, e0 + l, std::min(W, nb - l), l, b, s);
    for (int l = 0; l < nb; ++l)
      if (b.bad[l] != 0.0 && bad_elem < 0) bad_elem = static_cast<long>(e0 + l);
    scatter(in.conn, e0, nb, b, fx, fy, fz);
    // p_hg holds the stored hourglass energy of the woven elements (an elastic stiffness).
    s.add_to(nb, p_int, p_visc, e_hg_stored, e_stored, max_vol_err);
  }
}

}  // namespace LAMIFLOW_ISA
}  // namespace lamiflow::kernel
