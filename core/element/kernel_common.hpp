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
