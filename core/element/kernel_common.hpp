#pragma once
/// \file kernel_common.hpp
/// Shared pieces of the element kernels: SIMD batch size, the per-step inputs, the batch
/// force buffer and the deterministic scatter-add (STYLE.md 4).
#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace lamiflow::kernel {

constexpr int NB = 16;               ///< elements per SIMD batch

/// Per-batch scratch: nodal forces of the batch before the scatter-add.
struct Batch {
  alignas(64) double f[24][NB];
  alignas(64) double bad[NB];
};

/// Per-element energy rates of one batch, summed after the SIMD loop in element order (so
/// the sums do not depend on the vector width, and the loop carries no reduction).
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

/// Branch-free minimum of three values (std::min with an initializer list is a loop over
/// memory, which keeps the element loops from vectorising).
[[gnu::always_inline]] inline double min3(double a, double b, double c) {
  const double ab = a < b ? a : b;
  return ab < c ? ab : c;
}


/// Inputs common to all kernels of one step.
struct StepIn {
  const double *x, *y, *z, *vx, *vy, *vz;
  const std::int32_t* conn;
  double dt;
  double q1, q2;
  bool store, energy;
};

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


}  // namespace lamiflow::kernel
