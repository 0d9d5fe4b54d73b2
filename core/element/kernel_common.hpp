#pragma once
/// \file kernel_common.hpp
/// Shared pieces of the element kernels: the SIMD pack type the laws are instantiated with,
/// the per-step inputs, the batch force buffer and the deterministic scatter-add (STYLE.md 4).
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <limits>
#include <utility>

#include "core/tensor.hpp"

namespace lamiflow::kernel {

constexpr int NB = 16;  ///< elements per batch (force buffer and scatter-add)

/// Inputs common to all kernels of one step.
struct StepIn {
  const double *x, *y, *z, *vx, *vy, *vz;
  const std::int32_t* conn;
  double dt;
  double q1, q2;
  bool store, energy;
  /// Translational density per element under selective mass scaling (nullptr: lumped mass
  /// only); the stable step then also covers the in-plane modes at this density.
  const double* rho_in = nullptr;
  /// Time over which this step advances the fibre orientation, Eq. (9) (s): the accumulated
  /// time of the last time.orientation_interval steps on an update step, 0 on the steps
  /// between (A kept); < 0: dt (every step).
  double dt_orient = -1.0;
};

}  // namespace lamiflow::kernel

/// Instruction set of this translation unit. Everything whose code depends on it (the pack
/// width W, the packs, the kernels) lives in an inline namespace of that name, so that the
/// element kernels can be compiled twice into one program, for the build's ISA and for
/// AVX-512 (core/element/chunk_kernels.hpp), without two definitions of one symbol. The plain
/// data handed between the two (StepIn, SuspensionData, OrthotropicData) stays outside.
#if defined(__AVX512F__)
#define LAMIFLOW_ISA avx512
#elif defined(__AVX__)
#define LAMIFLOW_ISA avx2
#else
#define LAMIFLOW_ISA baseline
#endif

namespace lamiflow::kernel {
inline namespace LAMIFLOW_ISA {

/// Elements per SIMD pack: one vector register of doubles. The project builds for x86-64-v3
/// (AVX2: 4 doubles) and adds AVX-512 kernels (8 doubles) where the compiler can make them;
/// the other widths keep the code correct, and ABI-clean, elsewhere.
#if defined(__AVX512F__)
constexpr int W = 8;
#elif defined(__AVX__)
constexpr int W = 4;
#else
constexpr int W = 2;
#endif
static_assert(NB % W == 0, "a batch holds whole packs");

/// Lane-wise comparison result: all bits set where true.
struct Mask {
  using V = std::int64_t __attribute__((vector_size(W * sizeof(double))));
  V m;
  friend Mask operator&(Mask a, Mask b) { return {a.m & b.m}; }
};

/// W doubles processed by the same instructions: one lane per element (or node). The laws are
/// templates on the scalar (STYLE.md 3) and run unchanged on packs, which is how the kernels
/// vectorise. GCC 12 leaves the element loop scalar under `#pragma omp simd` for x86-64-v3:
/// local arrays passed by reference become per-lane arrays in memory ("not suitable for
/// scatter store"), and arithmetic under any condition blocks if-conversion (with the default
/// -ftrapping-math, AVX2 has no masked arithmetic). GCC vector extensions compile one-to-one to
/// packed instructions instead. Arithmetic is IEEE, lane by lane, as in the scalar code
/// (contraction into FMA aside); branches become selects.
struct Pack {
  using V = double __attribute__((vector_size(W * sizeof(double))));
  V v;

  Pack() = default;
  /// Broadcast; implicit, so that T(2) * x and 0.5 * x read as in the scalar code.
  Pack(double s) : v(broadcast(s, std::make_index_sequence<W>{})) {}
  static Pack raw(V x) {
    Pack p;
    p.v = x;
    return p;
  }
  /// Lanes p[idx[0]], ..., p[idx[W-1]].
  static Pack gather(const double* p, const std::int32_t (&idx)[W]) {
    return raw(gather(p, idx, std::make_index_sequence<W>{}));
  }
  double operator[](int i) const { return v[i]; }

  friend Pack operator+(Pack a, Pack b) { return raw(a.v + b.v); }
  friend Pack operator-(Pack a, Pack b) { return raw(a.v - b.v); }
  friend Pack operator*(Pack a, Pack b) { return raw(a.v * b.v); }
  friend Pack operator/(Pack a, Pack b) { return raw(a.v / b.v); }
  friend Pack operator-(Pack a) { return raw(-a.v); }
  Pack& operator+=(Pack b) { v += b.v; return *this; }
  Pack& operator-=(Pack b) { v -= b.v; return *this; }
  Pack& operator*=(Pack b) { v *= b.v; return *this; }
  friend Mask operator<(Pack a, Pack b) { return {a.v < b.v}; }
  friend Mask operator>(Pack a, Pack b) { return {a.v > b.v}; }
  friend Mask operator<=(Pack a, Pack b) { return {a.v <= b.v}; }
  friend Mask operator>=(Pack a, Pack b) { return {a.v >= b.v}; }

 private:
  template <std::size_t... I>
  static V broadcast(double s, std::index_sequence<I...>) {
    return V{((void)I, s)...};
  }
  template <class Idx, std::size_t... I>
  static V gather(const double* p, const Idx& idx, std::index_sequence<I...>) {
    return V{p[idx[I]]...};
  }
};

/// Lane-wise `m ? a : b`.
inline Pack select(Mask m, Pack a, Pack b) { return Pack::raw(m.m ? a.v : b.v); }

/// `a > b ? a : b` lane by lane (NaN in a gives b), for double and Pack alike.
inline Pack larger(Pack a, Pack b) { return select(a > b, a, b); }
inline double larger(double a, double b) { return a > b ? a : b; }
/// `a < b ? a : b` lane by lane.
inline Pack smaller(Pack a, Pack b) { return select(a < b, a, b); }
inline double smaller(double a, double b) { return a < b ? a : b; }

inline Pack sqrt(Pack a) {
  for (int i = 0; i < W; ++i) a.v[i] = std::sqrt(a.v[i]);
  return a;
}
inline Pack log(Pack a) {
  for (int i = 0; i < W; ++i) a.v[i] = std::log(a.v[i]);
  return a;
}
inline Pack abs(Pack a) {
  for (int i = 0; i < W; ++i) a.v[i] = std::abs(a.v[i]);
  return a;
}
/// Lanes that are neither infinite nor NaN.
inline Mask isfinite(Pack a) { return abs(a) <= Pack(std::numeric_limits<double>::max()); }

/// Lane-wise call of a scalar function (laws written for double only, or with branches):
/// r[i] = f(a[i], b[i], ...).
template <class F, class... P>
inline Pack lanewise(F f, const P&... p) {
  Pack r = 0.0;
  for (int i = 0; i < W; ++i) r.v[i] = f(p[i]...);
  return r;
}

/// Lane i of a pack of symmetric tensors, and its inverse.
inline Sym3<double> lane(const Sym3<Pack>& a, int i) {
  return {a.xx[i], a.yy[i], a.zz[i], a.xy[i], a.xz[i], a.yz[i]};
}
inline void set_lane(Sym3<Pack>& a, int i, const Sym3<double>& s) {
  a.xx.v[i] = s.xx;
  a.yy.v[i] = s.yy;
  a.zz.v[i] = s.zz;
  a.xy.v[i] = s.xy;
  a.xz.v[i] = s.xz;
  a.yz.v[i] = s.yz;
}
inline Spin<double> lane(const Spin<Pack>& w, int i) { return {w.w12[i], w.w13[i], w.w23[i]}; }

/// Element data p[e0 .. e0+n) as a pack (n <= W). Lanes past n repeat the last element, so
/// that they compute finite values; their results are never stored.
inline Pack load(const double* p, int n) {
  Pack r;
  if (n == W) {
    std::memcpy(&r.v, p, sizeof(r.v));
    return r;
  }
  for (int i = 0; i < W; ++i) r.v[i] = p[i < n ? i : n - 1];
  return r;
}
/// Lanes where the strided integers q[0], q[stride], ... are negative (n <= W of them; lanes
/// past n are false).
inline Mask negative(const std::int32_t* q, int stride, int n) {
  Pack r = 0.0;
  if (n == W) {
    for (int i = 0; i < W; ++i) r.v[i] = q[stride * i];
  } else {
    for (int i = 0; i < n; ++i) r.v[i] = q[stride * i];
  }
  return r < 0.0;
}
/// Store the first n lanes of v to p[0 .. n).
inline void store(double* p, Pack v, int n) {
  if (n == W) {
    std::memcpy(p, &v.v, sizeof(v.v));
    return;
  }
  for (int i = 0; i < n; ++i) p[i] = v.v[i];
}

/// Per-batch scratch: nodal forces of the batch before the scatter-add.
struct Batch {
  alignas(64) double f[24][NB];
  alignas(64) double bad[NB];
};

/// Per-element energy rates of one batch, summed after the element loop in element order
/// (the sums then do not depend on the pack width).
struct BatchSums {
  alignas(64) double p_int[NB];     ///< internal power -f.v
  alignas(64) double p_visc[NB];    ///< viscous dissipation rate
  alignas(64) double p_hg[NB];      ///< hourglass power
  alignas(64) double e_stored[NB];  ///< stored energy (at energy steps, else 0)
  alignas(64) double vol_err[NB];   ///< |J - 1|

  void add_to(int nb, double& p_int_sum, double& p_visc_sum, double& p_hg_sum,
              double& e_stored_sum, double& max_vol_err) const {
    for (int l = 0; l < nb; ++l) {
      p_int_sum += p_int[l];
      p_visc_sum += p_visc[l];
      p_hg_sum += p_hg[l];
      e_stored_sum += e_stored[l];
      max_vol_err = vol_err[l] > max_vol_err ? vol_err[l] : max_vol_err;
    }
  }
};

/// Stable step of the damped central-difference scheme, omega^2 dt^2 + 2 lambda dt <= 4
/// (core/README.md "Time step"): 4 / (lambda + sqrt(lambda^2 + 4 omega^2)).
inline Pack damped_stable_dt(Pack w2, Pack lam) { return 4.0 / (lam + sqrt(lam * lam + 4.0 * w2)); }

/// Stable step of the pack's elements: P-wave modulus M and viscous modulus ev at density rho
/// over the length lc = V / A_max; with selective mass scaling (StepIn::rho_in) also the modes
/// in which each zeta edge moves rigidly, at the translational density over the in-plane length
/// V / sqrt(aside) (aside: squared largest side face), lambda raised by hg_v / rho_in (the
/// viscous hourglass, nu / V; 0 for the elastic layer, whose physical hourglass stiffness is
/// within 4 M / (rho L^2)). core/README.md "Time step" and "Selective mass scaling".
inline Pack pack_stable_dt(const StepIn& in, std::size_t e, int n, Pack M, Pack ev, Pack rho, Pack lc, Pack vol,
                           Pack aside, Pack hg_v) {
  const Pack lc2 = lc * lc;
  Pack dte = damped_stable_dt(4.0 * M / (rho * lc2), 4.0 * ev / (rho * lc2));
  if (in.rho_in) {
    const Pack rin = load(in.rho_in + e, n);
    const Pack lin = vol / sqrt(aside);
    const Pack li2 = lin * lin;
    dte = smaller(dte, damped_stable_dt(4.0 * M / (rin * li2), 4.0 * ev / (rin * li2) + hg_v / rin));
  }
  return dte;
}

/// Columns of m orthonormalised (Gram-Schmidt): the element's current parametric frame.
/// T = double or Pack (lane by lane).
template <class T>
inline Mat3<T> gram_schmidt(const Mat3<T>& m) {
  using std::sqrt;
  T e1[3] = {m.m[0][0], m.m[1][0], m.m[2][0]};
  const T n1 = 1.0 / sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
  for (T& v : e1) v *= n1;
  T e2[3] = {m.m[0][1], m.m[1][1], m.m[2][1]};
  const T p = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
  for (int i = 0; i < 3; ++i) e2[i] -= p * e1[i];
  const T n2 = 1.0 / sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
  for (T& v : e2) v *= n2;
  const T e3[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
  Mat3<T> r;
  for (int i = 0; i < 3; ++i) {
    r.m[i][0] = e1[i];
    r.m[i][1] = e2[i];
    r.m[i][2] = e3[i];
  }
  return r;
}

/// Nodal positions and velocities of the pack of elements e .. e+n (n <= W), [node][lane]:
/// the connectivity is transposed, and lanes past n repeat element e + n - 1 so that they
/// compute finite values (their results are not stored).
[[gnu::always_inline]] inline void gather_nodes(const StepIn& in, std::size_t e, int n, Pack (&x)[8], Pack (&y)[8],
                                                Pack (&z)[8], Pack (&vx)[8], Pack (&vy)[8], Pack (&vz)[8]) {
  std::int32_t c[8][W];
  for (int i = 0; i < W; ++i) {
    const std::int32_t* ce = in.conn + 8 * (e + (i < n ? i : n - 1));
#pragma GCC unroll 8
    for (int a = 0; a < 8; ++a) c[a][i] = ce[a];
  }
#pragma GCC unroll 8
  for (int a = 0; a < 8; ++a) {
    x[a] = Pack::gather(in.x, c[a]);
    y[a] = Pack::gather(in.y, c[a]);
    z[a] = Pack::gather(in.z, c[a]);
    vx[a] = Pack::gather(in.vx, c[a]);
    vy[a] = Pack::gather(in.vy, c[a]);
    vz[a] = Pack::gather(in.vz, c[a]);
  }
}

/// Scatter-add the batch forces into the node arrays. Serial within the chunk; chunks of one
/// colour share no nodes, so this needs no atomics and the sum order is fixed (deterministic).
inline void scatter(const std::int32_t* conn, std::size_t e0, int nb, const Batch& b, double* fx,
                    double* fy, double* fz) {
  for (int l = 0; l < nb; ++l) {
    const std::int32_t* c = conn + 8 * (e0 + l);
    for (int a = 0; a < 8; ++a) {
      fx[c[a]] += b.f[3 * a][l];
      fy[c[a]] += b.f[3 * a + 1][l];
      fz[c[a]] += b.f[3 * a + 2][l];
    }
  }
}

}  // namespace LAMIFLOW_ISA
}  // namespace lamiflow::kernel
