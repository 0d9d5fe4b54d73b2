/// \file orientation.cpp
/// Fibre-orientation evolution, Eq. (9) of the seed paper, with Folgar-Tucker diffusion,
/// the RSC model and the linear, quadratic, hybrid, IBOF and ORF closures.
///
/// References (keys as in the README references):
/// - [AdvaniTucker1987] S. G. Advani, C. L. Tucker, J. Rheol. 31 (1987) 751-784:
///   linear, quadratic and hybrid closures.
/// - [FolgarTucker1984] F. Folgar, C. L. Tucker, J. Reinf. Plast. Compos. 3 (1984) 98-119.
/// - [WangOGaraTucker2008] J. Wang, J. F. O'Gara, C. L. Tucker, J. Rheol. 52 (2008)
///   1179-1200: reduced strain closure (RSC).
/// - [ChungKwon2002] D. H. Chung, T. H. Kwon, J. Rheol. 46 (2002) 169-194: invariant-based
///   optimal fitting (IBOF) closure, 5th-order fit.
/// - [CintraTucker1995] J. S. Cintra, C. L. Tucker, J. Rheol. 39 (1995) 1095-1122:
///   orthotropic fitted closure (ORF).
#include "core/materials/orientation/orientation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <fmt/format.h>

#include "core/materials/orientation/closure_inline.hpp"

namespace lamiflow::orientation {

namespace {

using S = Sym3<double>;

/// Full 3x3 storage of a Sym3 (m[i][j] = S_ij).
void to_matrix(const S& s, double m[3][3]) {
  m[0][0] = s.xx;
  m[1][1] = s.yy;
  m[2][2] = s.zz;
  m[0][1] = m[1][0] = s.xy;
  m[0][2] = m[2][0] = s.xz;
  m[1][2] = m[2][1] = s.yz;
}

/// Symmetric part of a full 3x3 matrix.
S from_matrix(const double m[3][3]) {
  return {m[0][0], m[1][1], m[2][2], 0.5 * (m[0][1] + m[1][0]), 0.5 * (m[0][2] + m[2][0]),
          0.5 * (m[1][2] + m[2][1])};
}

/// sym(X D Y) = (X D Y + Y D X)/2 for symmetric X, D, Y.
S sym_triple(const S& x, const S& d, const S& y) {
  double xm[3][3], dm[3][3], ym[3][3], xd[3][3]{}, xdy[3][3]{};
  to_matrix(x, xm);
  to_matrix(d, dm);
  to_matrix(y, ym);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) xd[i][j] += xm[i][k] * dm[k][j];
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) xdy[i][j] += xd[i][k] * ym[k][j];
  return from_matrix(xdy);
}

/// S' = R^T S R: components of S in the frame whose basis vectors are the columns of R.
S to_frame(const S& s, const double r[3][3]) {
  double m[3][3], mr[3][3]{}, out[3][3]{};
  to_matrix(s, m);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) mr[i][j] += m[i][k] * r[k][j];
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) out[i][j] += r[k][i] * mr[k][j];
  return from_matrix(out);
}

/// S = R S' R^T: back from the frame of the columns of R.
S from_frame(const S& sp, const double r[3][3]) {
  double m[3][3], rm[3][3]{}, out[3][3]{};
  to_matrix(sp, m);
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) rm[i][j] += r[i][k] * m[k][j];
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 3; ++k)
      for (int j = 0; j < 3; ++j) out[i][j] += rm[i][k] * r[j][k];
  return from_matrix(out);
}

/// P S P for the permutation P that swaps axes i and j.
S swap_axes(const S& s, int i, int j) {
  int perm[3] = {0, 1, 2};
  perm[i] = j;
  perm[j] = i;
  double m[3][3], out[3][3];
  to_matrix(s, m);
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) out[a][b] = m[perm[a]][perm[b]];
  return from_matrix(out);
}

// IBOF fit coefficients of beta_3, beta_4, beta_6, Table I of [ChungKwon2002] (5th-order
// polynomial in the invariants II and III; beta_1, beta_2, beta_5 follow from the
// normalisation A_ijkk = A_ij). Monomial order: 1, II, II^2, III, III^2, II III,
// II^2 III, II III^2, II^3, III^3, II^3 III, II^2 III^2, II III^3, II^4, III^4, II^4 III,
// II^3 III^2, II^2 III^3, II III^4, II^5, III^5.
constexpr double IBOF_BETA3[21] = {
    0.24940908165786e2,  -0.435101153160329e3, 0.372389335663877e4,  0.703443657916476e4,
    0.823995187366106e6, -0.133931929894245e6, 0.880683515327916e6,  -0.991630690741981e7,
    -0.159392396237307e5, 0.800970026849796e7, -0.237010458689252e7, 0.379010599355267e8,
    -0.337010820273821e8, 0.322219416256417e5, -0.257258805870567e9, 0.214419090344474e7,
    -0.449275591851490e8, -0.213133920223355e8, 0.157076702372204e10, -0.232153488525298e5,
    -0.395769398304473e10};
constexpr double IBOF_BETA4[21] = {
    -0.497217790110754e0, 0.234980797511405e2,  -0.391044251397838e3, 0.153965820593506e3,
    0.152772950743819e6,  -0.213755248785646e4, -0.400138947092812e4, -0.185949305922308e7,
    0.296004865275814e4,  0.247717810054366e7,  0.101013983339062e6,  0.732341494213578e7,
    -0.147919027644202e8, -0.104092072189767e5, -0.635149929624336e8, -0.247435106210237e6,
    -0.902980378929272e7, 0.724969796807399e7,  0.487093452892595e9,  0.138088690964946e5,
    -0.160162178614234e10};
constexpr double IBOF_BETA6[21] = {
    0.234146291570999e2,  -0.412048043372534e3, 0.319553200392089e4,  0.573259594331015e4,
    -0.485212803064813e5, -0.605006113515592e5, -0.477173740017567e5, 0.599066486689836e7,
    -0.110656935176569e5, -0.460543580680696e8, 0.203042960322874e7,  -0.556606156734835e8,
    0.567424911007837e9,  0.128967058686204e5,  -0.152752854956514e10, -0.499321746092534e7,
    0.132124828143333e9,  -0.162359994620983e10, 0.792526849882218e10, 0.466767581292985e4,
    -0.128050778279459e11};

/// IBOF closure [ChungKwon2002]:
///   A4 = b1 S(I I) + b2 S(I A) + b3 S(A A) + b4 S(I A^2) + b5 S(A A^2) + b6 S(A^2 A^2),
/// S() the fully symmetric part. For symmetric X, Y,
///   S(X Y):D = (X (Y:D) + Y (X:D) + 4 sym(X D Y))/6.
S ibof_contract(const S& a, const S& d) {
  const double ii = a.xx * a.yy + a.yy * a.zz + a.xx * a.zz - a.xy * a.xy - a.yz * a.yz -
                    a.xz * a.xz;
  const double iii = det(a);
  const double ii2 = ii * ii, ii3 = ii2 * ii, ii4 = ii3 * ii, ii5 = ii4 * ii;
  const double iii2 = iii * iii, iii3 = iii2 * iii, iii4 = iii3 * iii, iii5 = iii4 * iii;
  const double mono[21] = {1.0,        ii,          ii2,         iii,        iii2,
                           ii * iii,   ii2 * iii,   ii * iii2,   ii3,        iii3,
                           ii3 * iii,  ii2 * iii2,  ii * iii3,   ii4,        iii4,
                           ii4 * iii,  ii3 * iii2,  ii2 * iii3,  ii * iii4,  ii5,
                           iii5};
  double b3 = 0.0, b4 = 0.0, b6 = 0.0;
  for (int k = 0; k < 21; ++k) {
    b3 += IBOF_BETA3[k] * mono[k];
    b4 += IBOF_BETA4[k] * mono[k];
    b6 += IBOF_BETA6[k] * mono[k];
  }
  // Normalisation A_ijkk = A_ij with tr A = 1 and Cayley-Hamilton
  // (A^3 = A^2 - II A + III I): the coefficients of A^2, A and I of the contracted
  // tensor must be 0, 1 and 0. Solving them in turn gives b5, b2 and b1; this is the same
  // condition [ChungKwon2002] use to eliminate beta_1, beta_2 and beta_5.
  const double b5 = -0.8 * b3 - 1.4 * b4 - 1.2 * b6 * (1.0 - 4.0 / 3.0 * ii);
  const double b2 = 6.0 / 7.0 *
                    (1.0 - b3 / 3.0 - b5 * (1.0 - 6.0 * ii) / 6.0 - 2.0 / 3.0 * b6 * (iii - ii));
  const double b1 =
      -0.6 * (b2 / 6.0 + b4 * (1.0 - 2.0 * ii) / 6.0 + 2.0 / 3.0 * iii * (b5 + b6));

  const S id = identity_sym<double>();
  const S a2 = sym_product(a, a);
  const double trd = trace(d), ad = ddot(a, d), a2d = ddot(a2, d);
  const S t1 = (2.0 * trd) * id + 4.0 * d;
  const S t2 = ad * id + trd * a + 4.0 * sym_product(d, a);
  const S t3 = (2.0 * ad) * a + 4.0 * sym_triple(a, d, a);
  const S t4 = a2d * id + trd * a2 + 4.0 * sym_product(d, a2);
  const S t5 = a2d * a + ad * a2 + 4.0 * sym_triple(a, d, a2);
  const S t6 = (2.0 * a2d) * a2 + 4.0 * sym_triple(a2, d, a2);
  return (1.0 / 6.0) * (b1 * t1 + b2 * t2 + b3 * t3 + b4 * t4 + b5 * t5 + b6 * t6);
}

// ORF fit coefficients, [CintraTucker1995] (the "ORF" fit to Folgar-Tucker flows):
// principal components Abar_1111, Abar_2222, Abar_3333 as
// C0 + C1 l1 + C2 l1^2 + C3 l2 + C4 l2^2 + C5 l1 l2, l1 >= l2 >= l3 the eigenvalues of A.
constexpr double ORF_COEF[3][6] = {
    {0.060964, 0.371243, 0.555301, -0.369160, 0.318266, 0.371218},
    {0.124711, -0.389402, 0.258844, 0.086169, 0.796080, 0.544992},
    {1.228982, -2.054116, 0.821548, -2.260574, 1.053907, 1.819756}};

/// ORF closure [CintraTucker1995]: orthotropic A4 in the principal frame of A with fitted
/// Abar_iiii and Abar_iijj (i != j) from the normalisation Abar_iijj summed over j = l_i.
S orf_contract(const S& a, const S& d) {
  double lam[3], r[3][3];
  eigen_sym(a, lam, r);
  const double l1 = lam[0], l2 = lam[1];
  const double w[6] = {1.0, l1, l1 * l1, l2, l2 * l2, l1 * l2};
  double aiiii[3] = {0.0, 0.0, 0.0};
  for (int i = 0; i < 3; ++i)
    for (int k = 0; k < 6; ++k) aiiii[i] += ORF_COEF[i][k] * w[k];
  const double r1 = lam[0] - aiiii[0], r2 = lam[1] - aiiii[1], r3 = lam[2] - aiiii[2];
  const double a1122 = 0.5 * (r1 + r2 - r3);
  const double a1133 = 0.5 * (r1 - r2 + r3);
  const double a2233 = 0.5 * (-r1 + r2 + r3);
  const S dp = to_frame(d, r);
  const S bp = {aiiii[0] * dp.xx + a1122 * dp.yy + a1133 * dp.zz,
                a1122 * dp.xx + aiiii[1] * dp.yy + a2233 * dp.zz,
                a1133 * dp.xx + a2233 * dp.yy + aiiii[2] * dp.zz,
                2.0 * a1122 * dp.xy,
                2.0 * a1133 * dp.xz,
                2.0 * a2233 * dp.yz};
  return from_frame(bp, r);
}

/// RSC correction (L4 - M4:A4):D of [WangOGaraTucker2008], L4 = sum_r l_r e_r^4,
/// M4 = sum_r e_r^4, given a4_d = A4:D:  sum_r (l_r e_r.D.e_r - e_r.(A4:D).e_r) e_r e_r.
S rsc_correction(const S& a, const S& d, const S& a4_d) {
  double lam[3], r[3][3];
  eigen_sym(a, lam, r);
  const S dp = to_frame(d, r);
  const S bp = to_frame(a4_d, r);
  const S xp = {lam[0] * dp.xx - bp.xx, lam[1] * dp.yy - bp.yy, lam[2] * dp.zz - bp.zz,
                0.0, 0.0, 0.0};
  return from_frame(xp, r);
}

/// Eq. (9) of the seed paper with the chosen model, without the mirror average.
S plain_rate(const Params& p, const S& a, const S& d, const Spin<double>& w) {
  if (p.model == Model::jeffery && p.closure == Closure::quadratic)
    return jeffery_rate_quadratic(a, d, w, p.xi);
  const S a4_d = contract_closure(p.closure, a, d);
  switch (p.model) {
    case Model::jeffery:
      return jeffery_rate(a, d, w, p.xi, a4_d);
    case Model::folgar_tucker:
      return jeffery_rate(a, d, w, p.xi, a4_d) + folgar_tucker_diffusion(a, d, p.C_I);
    case Model::rsc: {
      // [WangOGaraTucker2008]: A4:D -> A4:D + (1 - kappa)(L4 - M4:A4):D and
      // C_I -> kappa C_I; no other factor (reference README convention, = fiberoripy).
      const S a4_d_rsc = a4_d + (1.0 - p.kappa_rsc) * rsc_correction(a, d, a4_d);
      return jeffery_rate(a, d, w, p.xi, a4_d_rsc) +
             folgar_tucker_diffusion(a, d, p.kappa_rsc * p.C_I);
    }
  }
  throw std::logic_error("orientation: unhandled model");
}

/// One step of length h of the chosen scheme (L, hence D and W, constant over the step).
S step(const Params& p, const S& a, const S& d, const Spin<double>& w, double h, Scheme s) {
  switch (s) {
    case Scheme::euler:
      return a + h * orientation_rate(p, a, d, w);
    case Scheme::heun: {
      const S k1 = orientation_rate(p, a, d, w);
      const S k2 = orientation_rate(p, a + h * k1, d, w);
      return a + (0.5 * h) * (k1 + k2);
    }
    case Scheme::rk4: {
      const S k1 = orientation_rate(p, a, d, w);
      const S k2 = orientation_rate(p, a + (0.5 * h) * k1, d, w);
      const S k3 = orientation_rate(p, a + (0.5 * h) * k2, d, w);
      const S k4 = orientation_rate(p, a + h * k3, d, w);
      return a + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4);
    }
  }
  throw std::logic_error("orientation: unhandled scheme");
}

/// All seven principal minors >= 0: the exact PSD test for a symmetric 3x3 matrix.
bool principal_minors_nonnegative(const S& a) {
  return a.xx >= 0.0 && a.yy >= 0.0 && a.zz >= 0.0 && a.xx * a.yy - a.xy * a.xy >= 0.0 &&
         a.xx * a.zz - a.xz * a.xz >= 0.0 && a.yy * a.zz - a.yz * a.yz >= 0.0 && det(a) >= 0.0;
}

bool all_finite(const S& a) {
  return std::isfinite(a.xx) && std::isfinite(a.yy) && std::isfinite(a.zz) &&
         std::isfinite(a.xy) && std::isfinite(a.xz) && std::isfinite(a.yz);
}

}  // namespace

double xi_from_aspect_ratio(double a) {
  if (!(a >= 1.0))
    throw std::invalid_argument(fmt::format(
        "fibre aspect ratio a = {} is outside the admissible range 1 <= a <= inf "
        "(Eq. (4) of the seed paper, a = l/d)",
        a));
  if (std::isinf(a)) return 1.0;
  if (a > 1e100) {
    // a^2 would overflow; (1 - a^-2)/(1 + a^-2) is the same expression.
    const double r = (1.0 / a) * (1.0 / a);
    return (1.0 - r) / (1.0 + r);
  }
  const double a2 = a * a;
  return (a2 - 1.0) / (a2 + 1.0);
}

Model parse_model(std::string_view n) {
  if (n == "jeffery") return Model::jeffery;
  if (n == "folgar-tucker" || n == "ft") return Model::folgar_tucker;
  if (n == "rsc") return Model::rsc;
  throw std::invalid_argument(fmt::format(
      "orientation model \"{}\" is not known; admissible: jeffery, folgar-tucker (or ft), rsc",
      n));
}

Closure parse_closure(std::string_view n) {
  if (n == "linear") return Closure::linear;
  if (n == "quadratic") return Closure::quadratic;
  if (n == "hybrid") return Closure::hybrid;
  if (n == "ibof") return Closure::ibof;
  if (n == "orf") return Closure::orf;
  throw std::invalid_argument(fmt::format(
      "closure \"{}\" is not known; admissible: linear, quadratic, hybrid, ibof, orf", n));
}

Scheme parse_scheme(std::string_view n) {
  if (n == "euler") return Scheme::euler;
  if (n == "heun") return Scheme::heun;
  if (n == "rk4") return Scheme::rk4;
  throw std::invalid_argument(
      fmt::format("time scheme \"{}\" is not known; admissible: euler, heun, rk4", n));
}

std::string_view name(Model m) {
  switch (m) {
    case Model::jeffery:
      return "jeffery";
    case Model::folgar_tucker:
      return "folgar-tucker";
    case Model::rsc:
      return "rsc";
  }
  return "?";
}

std::string_view name(Closure c) {
  switch (c) {
    case Closure::linear:
      return "linear";
    case Closure::quadratic:
      return "quadratic";
    case Closure::hybrid:
      return "hybrid";
    case Closure::ibof:
      return "ibof";
    case Closure::orf:
      return "orf";
  }
  return "?";
}

std::string_view name(Scheme s) {
  switch (s) {
    case Scheme::euler:
      return "euler";
    case Scheme::heun:
      return "heun";
    case Scheme::rk4:
      return "rk4";
  }
  return "?";
}

void validate(const Params& p) {
  if (!(p.xi >= 0.0 && p.xi <= 1.0))
    throw std::invalid_argument(fmt::format(
        "shape factor xi = {} violates 0 <= xi <= 1 (Eq. (4): xi = (a^2 - 1)/(a^2 + 1), a >= 1)",
        p.xi));
  if (!(p.C_I >= 0.0) || std::isinf(p.C_I))
    throw std::invalid_argument(fmt::format(
        "interaction coefficient C_I = {} violates 0 <= C_I < inf (Folgar-Tucker)", p.C_I));
  if (!(p.kappa_rsc > 0.0 && p.kappa_rsc <= 1.0))
    throw std::invalid_argument(
        fmt::format("RSC strain-reduction factor kappa = {} violates 0 < kappa <= 1",
                    p.kappa_rsc));
  const AxisSwap& m = p.mirror;
  const bool none = m.first == -1 && m.second == -1;
  const bool valid = m.first >= 0 && m.first < 3 && m.second >= 0 && m.second < 3 &&
                     m.first != m.second;
  if (!none && !valid)
    throw std::invalid_argument(fmt::format(
        "mirror axes ({}, {}) are not admissible: two distinct axes in 0..2, or (-1, -1) "
        "for none",
        m.first, m.second));
}

Sym3<double> contract_closure(Closure c, const Sym3<double>& A, const Sym3<double>& D) {
  switch (c) {
    case Closure::linear:
      return linear_contract(A, D);
    case Closure::quadratic:
      return quadratic_contract(A, D);
    case Closure::hybrid:
      return hybrid_contract(A, D);
    case Closure::ibof:
      return ibof_contract(A, D);
    case Closure::orf:
      return orf_contract(A, D);
  }
  throw std::logic_error("orientation: unhandled closure");
}

double double_contract_closure(Closure c, const Sym3<double>& A, const Sym3<double>& D) {
  switch (c) {
    case Closure::linear:
      return linear_double_contract(A, D);
    case Closure::quadratic:
      return quadratic_double_contract(A, D);
    case Closure::hybrid:
      return hybrid_double_contract(A, D);
    case Closure::ibof:
    case Closure::orf:
      return ddot(contract_closure(c, A, D), D);
  }
  throw std::logic_error("orientation: unhandled closure");
}

Sym3<double> orientation_rate(const Params& p, const Sym3<double>& A, const Sym3<double>& D,
                              const Spin<double>& W) {
  if (!p.mirror.active()) return plain_rate(p, A, D, W);
  // Filippov average over the mirror P (see AxisSwap): (f(A) + P f(P A P) P)/2. With
  // P D P = D and P W P = W this is f itself wherever f is continuous.
  const int i = p.mirror.first, j = p.mirror.second;
  const S f = plain_rate(p, A, D, W);
  const S g = swap_axes(plain_rate(p, swap_axes(A, i, j), D, W), i, j);
  return 0.5 * (f + g);
}

Sym3<double> advance(const Params& p, const Sym3<double>& A, const Sym3<double>& D,
                     const Spin<double>& W, double dt, Scheme scheme, int substeps) {
  if (substeps < 1)
    throw std::invalid_argument(
        fmt::format("orientation advance: substeps = {} violates substeps >= 1", substeps));
  const double h = dt / substeps;
  S a = A;
  for (int k = 0; k < substeps; ++k) a = step(p, a, D, W, h, scheme);
  return project_admissible(a);
}

Sym3<double> project_admissible(const Sym3<double>& A) {
  if (!all_finite(A)) return A;
  if (principal_minors_nonnegative(A)) {
    const double tr = trace(A);
    if (tr > 0.0) return (1.0 / tr) * A;
    return (1.0 / 3.0) * identity_sym<double>();
  }
  double lam[3], r[3][3];
  eigen_sym(A, lam, r);
  double sum = 0.0;
  for (double& l : lam) {
    l = std::max(l, 0.0);
    sum += l;
  }
  if (!(sum > 0.0)) return (1.0 / 3.0) * identity_sym<double>();
  const S diag = {lam[0] / sum, lam[1] / sum, lam[2] / sum, 0.0, 0.0, 0.0};
  return from_frame(diag, r);
}

Sym3<double> project_admissible_fast(const Sym3<double>& A) {
  if (!all_finite(A)) return A;
  const double q = trace(A) / 3.0;
  const double p1 = A.xy * A.xy + A.xz * A.xz + A.yz * A.yz;
  const double p2 = (A.xx - q) * (A.xx - q) + (A.yy - q) * (A.yy - q) + (A.zz - q) * (A.zz - q) + 2.0 * p1;
  const double p = std::sqrt(p2 / 6.0);
  if (!(p > 1e-8)) return project_admissible(A);
  // The smallest eigenvalue l3 (and l2, for the separation test). First by Newton's method on
  // the characteristic polynomial det(l I - A) = l^3 - I1 l^2 + I2 l - I3 from l = 0: in the
  // common case (l3 slightly below 0, l2 well above) it converges quadratically, the error
  // shrinking by about |l3| / l2 per step, with no transcendental function (the trigonometric
  // solution below costs one acos and two cos, and was 15 % of a battery-carrier step).
  // Accepted when it has converged to a negative root below both roots of the deflated
  // quadratic; otherwise the trigonometric solution.
  double l2 = 0.0, l3 = 0.0;
  bool found = false;
  {
    const double i1 = 3.0 * q;
    const double i2 = A.xx * A.yy + A.xx * A.zz + A.yy * A.zz - p1;
    const double i3 = det(A);
    double l = 0.0;
    for (int it = 0, close = 0; it < 16 && close < 2; ++it) {
      const double f = ((l - i1) * l + i2) * l - i3;
      const double fp = (3.0 * l - 2.0 * i1) * l + i2;
      if (!(std::abs(fp) > 1e-300)) break;
      const double dl = f / fp;
      l -= dl;
      if (std::abs(dl) < 1e-9) ++close;  // then one more step: error ~ (1e-9)^2 * |f''/f'|
    }
    const double s2 = i1 - l;          // l1 + l2
    const double pr = i2 - l * s2;     // l1 l2
    const double disc = s2 * s2 - 4.0 * pr;
    if (std::isfinite(l) && l < 0.0 && disc >= 0.0 && s2 > 0.0) {
      const double lo = 2.0 * pr / (s2 + std::sqrt(disc));  // the smaller root, without cancellation
      const double resid = ((l - i1) * l + i2) * l - i3;
      if (lo > l && std::abs(resid) <= 1e-14) {
        l3 = l;
        l2 = lo;
        found = true;
      }
    }
  }
  if (!found) {
    const S B = {(A.xx - q) / p, (A.yy - q) / p, (A.zz - q) / p, A.xy / p, A.xz / p, A.yz / p};
    const double r = std::clamp(0.5 * det(B), -1.0, 1.0);
    const double phi = std::acos(r) / 3.0;
    const double l1 = q + 2.0 * p * std::cos(phi);
    l3 = q + 2.0 * p * std::cos(phi + 2.0 * M_PI / 3.0);
    l2 = 3.0 * q - l1 - l3;
  }
  if (!(l3 < 0.0)) {  // admissible up to the round-off of the minors test: rescale only
    const double tr = trace(A);
    return tr > 0.0 ? (1.0 / tr) * A : project_admissible(A);
  }
  if (!(l2 > 0.0) || !(l2 - l3 > 1e-6)) return project_admissible(A);
  // Eigenvector of l3: the largest cross product of two rows of A - l3 I.
  const double m[3][3] = {{A.xx - l3, A.xy, A.xz}, {A.xy, A.yy - l3, A.yz}, {A.xz, A.yz, A.zz - l3}};
  double best[3] = {0, 0, 0}, bn = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double* a = m[i];
    const double* b = m[(i + 1) % 3];
    const double c[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    const double n2 = c[0] * c[0] + c[1] * c[1] + c[2] * c[2];
    if (n2 > bn) {
      bn = n2;
      best[0] = c[0], best[1] = c[1], best[2] = c[2];
    }
  }
  if (!(bn > 1e-24)) return project_admissible(A);
  const double inv = 1.0 / std::sqrt(bn);
  const double e[3] = {best[0] * inv, best[1] * inv, best[2] * inv};
  const S out = {A.xx - l3 * e[0] * e[0], A.yy - l3 * e[1] * e[1], A.zz - l3 * e[2] * e[2],
                 A.xy - l3 * e[0] * e[1], A.xz - l3 * e[0] * e[2], A.yz - l3 * e[1] * e[2]};
  const double tr = trace(out);
  if (!(tr > 0.0)) return project_admissible(A);
  return (1.0 / tr) * out;
}

bool is_admissible(const Sym3<double>& A, double tol, double* min_eigenvalue) {
  if (!all_finite(A)) {
    if (min_eigenvalue) *min_eigenvalue = std::numeric_limits<double>::quiet_NaN();
    return false;
  }
  const bool trace_ok = std::abs(trace(A) - 1.0) <= tol;
  if (!min_eigenvalue && principal_minors_nonnegative(A)) return trace_ok;
  double lam[3], r[3][3];
  eigen_sym(A, lam, r);
  if (min_eigenvalue) *min_eigenvalue = lam[2];
  return trace_ok && lam[2] >= -tol;
}

void eigen_sym(const Sym3<double>& A, double values[3], double vecs[3][3]) {
  // Cyclic Jacobi rotations: unconditionally convergent, accurate for repeated and
  // clustered eigenvalues, and exact (no rotation at all) for a diagonal A, so that states
  // on a coordinate frame keep exact coordinate eigenvectors.
  double a[3][3], v[3][3] = {{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}};
  to_matrix(A, a);
  constexpr int PAIRS[3][2] = {{0, 1}, {0, 2}, {1, 2}};
  constexpr int MAX_SWEEPS = 64;
  for (int sweep = 0; sweep < MAX_SWEEPS; ++sweep) {
    const double off = std::abs(a[0][1]) + std::abs(a[0][2]) + std::abs(a[1][2]);
    if (!(off > 0.0)) break;  // converged (or NaN input)
    for (const auto& pq : PAIRS) {
      const int p = pq[0], q = pq[1], o = 3 - p - q;
      const double apq = a[p][q];
      const double g = 100.0 * std::abs(apq);
      // After a few sweeps, drop off-diagonals below the rounding of both diagonals.
      if (sweep > 3 && std::abs(a[p][p]) + g == std::abs(a[p][p]) &&
          std::abs(a[q][q]) + g == std::abs(a[q][q])) {
        a[p][q] = a[q][p] = 0.0;
        continue;
      }
      if (apq == 0.0) continue;
      const double theta = (a[q][q] - a[p][p]) / (2.0 * apq);
      double t;
      if (std::abs(theta) > 1e150) {
        t = 0.5 / theta;
      } else {
        t = 1.0 / (std::abs(theta) + std::sqrt(theta * theta + 1.0));
        if (theta < 0.0) t = -t;
      }
      const double c = 1.0 / std::sqrt(t * t + 1.0);
      const double s = t * c;
      const double aop = a[o][p], aoq = a[o][q];
      a[o][p] = a[p][o] = c * aop - s * aoq;
      a[o][q] = a[q][o] = s * aop + c * aoq;
      a[p][p] -= t * apq;
      a[q][q] += t * apq;
      a[p][q] = a[q][p] = 0.0;
      for (int k = 0; k < 3; ++k) {
        const double vkp = v[k][p], vkq = v[k][q];
        v[k][p] = c * vkp - s * vkq;
        v[k][q] = s * vkp + c * vkq;
      }
    }
  }
  int idx[3] = {0, 1, 2};
  std::stable_sort(idx, idx + 3, [&](int x, int y) { return a[x][x] > a[y][y]; });
  for (int k = 0; k < 3; ++k) {
    values[k] = a[idx[k]][idx[k]];
    for (int i = 0; i < 3; ++i) vecs[i][k] = v[i][idx[k]];
  }
  const double d = vecs[0][0] * (vecs[1][1] * vecs[2][2] - vecs[1][2] * vecs[2][1]) -
                   vecs[0][1] * (vecs[1][0] * vecs[2][2] - vecs[1][2] * vecs[2][0]) +
                   vecs[0][2] * (vecs[1][0] * vecs[2][1] - vecs[1][1] * vecs[2][0]);
  if (d < 0.0)
    for (int i = 0; i < 3; ++i) vecs[i][2] = -vecs[i][2];
}

}  // namespace lamiflow::orientation
