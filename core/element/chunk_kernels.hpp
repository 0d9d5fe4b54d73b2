#pragma once
/// \file chunk_kernels.hpp
/// The element kernels of one chunk, chosen once per process for the CPU: AVX-512 (8 elements
/// per pack) where the CPU has it and the build could make it, else the build's ISA (x86-64-v3:
/// AVX2, 4 elements). Both sets run the same source (suspension_kernel.hpp,
/// orthotropic_kernel.hpp) and agree to round-off (test KernelIsa.*).
///
/// Why not the whole program for AVX-512: Debian 12's g++ 12.2 builds wrong vector constants
/// with AVX-512 enabled (core/README.md "Known limitations"), so only the kernels, which the
/// verification suite and the ISA comparison test run, are compiled for it, and their object
/// is checked to define no symbol outside its namespace (test KernelIsa.Avx512ObjectDefinesOnlyItsOwnSymbols).
///
/// Environment: LAMIFLOW_KERNEL_ISA = auto (default) | avx512 | <build ISA> forces a set.
#include <cstddef>
#include <string>
#include <vector>

#include "core/element/kernel_common.hpp"
#include "core/materials/orthotropic_kernel.hpp"
#include "core/materials/suspension_kernel.hpp"

namespace lamiflow::kernel {

/// One suspension chunk, seed Eqs. (9), (11)-(19) (suspension_chunk).
using SuspensionChunkFn = void (*)(const StepIn& in, const SuspensionParams& mp, const SuspensionData& d,
                                   std::size_t e_begin, std::size_t e_end, double* fx, double* fy, double* fz,
                                   double& p_int, double& p_visc, double& p_hg, double& e_stored,
                                   double& max_vol_err, long& bad_elem);
/// One woven (orthotropic) chunk (orthotropic_chunk).
using OrthotropicChunkFn = void (*)(const StepIn& in, const std::array<double, 36>& C, double mwave,
                                    const OrthotropicData& d, std::size_t e_begin, std::size_t e_end,
                                    double* fx, double* fy, double* fz, double& p_int, double& p_visc,
                                    double& e_hg_stored, double& e_stored, double& max_vol_err,
                                    long& bad_elem);

struct ChunkKernels {
  const char* isa;                   ///< "avx512", "avx2" or "baseline"
  int width;                         ///< elements per pack
  SuspensionChunkFn suspension[8];   ///< index 4 tensor + 2 adaptive + fast (suspension_index)
  OrthotropicChunkFn orthotropic;
};

constexpr int suspension_index(bool tensor, bool adaptive, bool fast) {
  return 4 * int(tensor) + 2 * int(adaptive) + int(fast);
}

/// The set in use (chosen on the first call: LAMIFLOW_KERNEL_ISA, else the widest the CPU runs).
const ChunkKernels& chunk_kernels();
/// Kernel sets this build has and this CPU runs, widest first.
std::vector<std::string> available_kernel_isas();
/// Use the named set from now on ("auto": the widest). Throws std::invalid_argument naming the
/// available ones when it is not available. Not thread-safe: call between runs.
void select_kernel_isa(const std::string& isa);

}  // namespace lamiflow::kernel
