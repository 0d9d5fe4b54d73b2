#pragma once
/// \file orthotropic_kernel.hpp
/// Element kernel of the WFT layer: St. Venant-Kirchhoff in material axes, total Lagrangian,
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

/// Columns of m orthonormalised (Gram-Schmidt): the element's current parametric frame.
inline Mat3<double> gram_schmidt(const Mat3<double>& m) {
  double e1[3] = {m.m[0][0], m.m[1][0], m.m[2][0]};
  const double n1 = 1.0 / std::sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  for (double& v : e1) v *= n1;
  double e2[3] = {m.m[0][1], m.m[1][1], m.m[2][1]};
  const double p = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
  for (int i = 0; i < 3; ++i) e2[i] -= p * e1[i];
  const double n2 = 1.0 / std::sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
  for (double& v : e2) v *= n2;
  const double e3[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
  Mat3<double> r;
  for (int i = 0; i < 3; ++i) {
    r.m[i][0] = e1[i];
    r.m[i][1] = e2[i];
    r.m[i][2] = e3[i];
  }
  return r;
}

void orthotropic_chunk(const StepIn& in, const std::array<double, 36>& C, double mwave,
                       const OrthotropicData& d, std::size_t e_begin, std::size_t e_end, double* fx,
                       double* fy, double* fz, double& p_int, double& p_visc, double& e_hg_stored,
                       double& e_stored, double& max_vol_err, long& bad_elem) {
  Batch b;
  for (std::size_t e0 = e_begin; e0 < e_end; e0 += NB) {
    const int nb = static_cast<int>(std::min<std::size_t>(NB, e_end - e0));
    double s_int = 0.0, s_visc = 0.0, s_hg = 0.0, s_store = 0.0, s_vol = 0.0;
#pragma omp simd reduction(+ : s_int, s_visc, s_hg, s_store) reduction(max : s_vol)
    for (int l = 0; l < nb; ++l) {
      const std::size_t e = e0 + l;
      const std::int32_t* c = in.conn + 8 * e;
      double x[8], y[8], z[8], vx[8], vy[8], vz[8];
      for (int a = 0; a < 8; ++a) {
        x[a] = in.x[c[a]];
        y[a] = in.y[c[a]];
        z[a] = in.z[c[a]];
        vx[a] = in.vx[c[a]];
        vy[a] = in.vy[c[a]];
        vz[a] = in.vz[c[a]];
      }
      const Mat3<double> je = hex8::parametric_gradient(x, y, z);
      const Mat3<double> gv = hex8::parametric_gradient(vx, vy, vz);
      const double dete = det(je);
      const double vol = 8.0 * dete;
      const double v0 = d.V0[e];
      const double jac = vol / v0;
      Mat3<double> j0i;
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) j0i.m[i][j] = d.J0inv[3 * i + j][e];
      const Mat3<double> F = hex8::matmul(je, j0i);
      // Green-Lagrange strain and second Piola-Kirchhoff stress S = C : E.
      Sym3<double> E;
      E.xx = 0.5 * (F.m[0][0] * F.m[0][0] + F.m[1][0] * F.m[1][0] + F.m[2][0] * F.m[2][0] - 1.0);
      E.yy = 0.5 * (F.m[0][1] * F.m[0][1] + F.m[1][1] * F.m[1][1] + F.m[2][1] * F.m[2][1] - 1.0);
      E.zz = 0.5 * (F.m[0][2] * F.m[0][2] + F.m[1][2] * F.m[1][2] + F.m[2][2] * F.m[2][2] - 1.0);
      E.xy = 0.5 * (F.m[0][0] * F.m[0][1] + F.m[1][0] * F.m[1][1] + F.m[2][0] * F.m[2][1]);
      E.xz = 0.5 * (F.m[0][0] * F.m[0][2] + F.m[1][0] * F.m[1][2] + F.m[2][0] * F.m[2][2]);
      E.yz = 0.5 * (F.m[0][1] * F.m[0][2] + F.m[1][1] * F.m[1][2] + F.m[2][1] * F.m[2][2]);
      const double ev[6] = {E.xx, E.yy, E.zz, 2.0 * E.xy, 2.0 * E.xz, 2.0 * E.yz};
      double sv[6];
      for (int i = 0; i < 6; ++i)
        sv[i] = C[6 * i] * ev[0] + C[6 * i + 1] * ev[1] + C[6 * i + 2] * ev[2] + C[6 * i + 3] * ev[3] +
                C[6 * i + 4] * ev[4] + C[6 * i + 5] * ev[5];
      const Sym3<double> S{sv[0], sv[1], sv[2], sv[3], sv[4], sv[5]};
      // Bulk viscosity from the volumetric rate tr(D) = tr(L), L = (dv/dxi) J^-1.
      const Mat3<double> jinv = hex8::inverse(je, dete);
      double trd = 0.0;
      for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) trd += gv.m[i][k] * jinv.m[k][i];
      const double amax = std::sqrt(hex8::max_face_area_sq(x, y, z));
      const double lc = vol / amax;
      const double rho = d.rho[e];
      const double cw = std::sqrt(mwave / rho);
      const double q = trd < 0.0 ? rho * lc * (in.q2 * lc * trd * trd - in.q1 * cw * trd) : 0.0;
      // P = V0 F S J0^-T - q V J^-T.
      Mat3<double> fs;
      {
        const double s[3][3] = {{S.xx, S.xy, S.xz}, {S.xy, S.yy, S.yz}, {S.xz, S.yz, S.zz}};
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) fs.m[i][j] = F.m[i][0] * s[0][j] + F.m[i][1] * s[1][j] + F.m[i][2] * s[2][j];
      }
      Mat3<double> pm = hex8::matmul_bt(fs, j0i);
      for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) pm.m[i][j] = v0 * pm.m[i][j] - q * vol * jinv.m[j][i];
      // Hourglass: total-Lagrangian modes Q^alpha = (h^alpha . x - J c0^alpha) / 8, stiffness per
      // mode and element axis in the co-rotated frame R (objective under rigid rotation).
      double hx[4][3], r[4][3];
      hex8::hourglass_moments(x, y, z, hx);
      const Mat3<double> R = gram_schmidt(je);
      double hg_energy = 0.0;
      for (int al = 0; al < 4; ++al) {
        const double c0a[3] = {d.c0[3 * al][e], d.c0[3 * al + 1][e], d.c0[3 * al + 2][e]};
        double Q[3];
        for (int i = 0; i < 3; ++i)
          Q[i] = 0.125 * (hx[al][i] - (je.m[i][0] * c0a[0] + je.m[i][1] * c0a[1] + je.m[i][2] * c0a[2]));
        double floc[3];
        for (int k = 0; k < 3; ++k) {
          const double ql = R.m[0][k] * Q[0] + R.m[1][k] * Q[1] + R.m[2][k] * Q[2];
          const double kk = d.khg[3 * al + k][e];
          floc[k] = kk * ql;
          hg_energy += 0.5 * kk * ql * ql;
        }
        for (int i = 0; i < 3; ++i) {
          const double fa = R.m[i][0] * floc[0] + R.m[i][1] * floc[1] + R.m[i][2] * floc[2];
          r[al][i] = 0.125 * fa;
        }
        for (int i = 0; i < 3; ++i)
          for (int k = 0; k < 3; ++k) pm.m[i][k] -= r[al][i] * c0a[k];
      }
      double fxl[8], fyl[8], fzl[8];
      hex8::assemble_forces(pm, r, fxl, fyl, fzl);
      double pw = 0.0;
      for (int a = 0; a < 8; ++a) {
        b.f[3 * a][l] = fxl[a];
        b.f[3 * a + 1][l] = fyl[a];
        b.f[3 * a + 2][l] = fzl[a];
        pw -= fxl[a] * vx[a] + fyl[a] * vy[a] + fzl[a] * vz[a];
      }
      s_int += pw;
      s_visc += -q * trd * vol;
      const double evm = trd < 0.0 ? rho * lc * (in.q1 * cw - 2.0 * in.q2 * lc * trd) : 0.0;
      const double lc2 = lc * lc;
      const double w2 = 4.0 * mwave / (rho * lc2);
      const double lam = 4.0 * evm / (rho * lc2);
      d.dte[e] = 4.0 / (lam + std::sqrt(lam * lam + 4.0 * w2));
      b.bad[l] = (dete > 0.0 && std::isfinite(pw)) ? 0.0 : 1.0;
      const double ve = std::abs(jac - 1.0);
      s_vol = ve > s_vol ? ve : s_vol;
      if (in.energy) {
        s_store += 0.5 * ddot(S, E) * v0;
        s_hg += hg_energy;
      }
      if (in.store) {
        // Cauchy stress sigma = F S F^T / J - q I.
        const Mat3<double> sg = hex8::matmul_bt(fs, F);
        const double ij = 1.0 / jac;
        d.sig[0][e] = sg.m[0][0] * ij - q;
        d.sig[1][e] = sg.m[1][1] * ij - q;
        d.sig[2][e] = sg.m[2][2] * ij - q;
        d.sig[3][e] = 0.5 * (sg.m[0][1] + sg.m[1][0]) * ij;
        d.sig[4][e] = 0.5 * (sg.m[0][2] + sg.m[2][0]) * ij;
        d.sig[5][e] = 0.5 * (sg.m[1][2] + sg.m[2][1]) * ij;
        d.p[e] = -(d.sig[0][e] + d.sig[1][e] + d.sig[2][e]) / 3.0;
        d.jac[e] = jac;
        d.eta[e] = 0.0;
      }
    }
    for (int l = 0; l < nb; ++l)
      if (b.bad[l] != 0.0 && bad_elem < 0) bad_elem = static_cast<long>(e0 + l);
    scatter(in.conn, e0, nb, b, fx, fy, fz);
    p_int += s_int;
    p_visc += s_visc;
    e_hg_stored += s_hg;
    e_stored += s_store;
    max_vol_err = std::max(max_vol_err, s_vol);
  }
}


}  // namespace lamiflow::kernel
