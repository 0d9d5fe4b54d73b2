#include "core/element/chunk_kernels.hpp"

#include <atomic>
#include <cstdlib>
#include <stdexcept>

#include <fmt/format.h>

namespace lamiflow::kernel {

// The build's set (chunk_kernels_build.cpp, the inline namespace of this translation unit)
// and, when the build made it, the AVX-512 set (chunk_kernels_avx512.cpp).
inline namespace LAMIFLOW_ISA {
const ChunkKernels& isa_kernels();
}
#if defined(LAMIFLOW_AVX512_KERNELS)
namespace avx512 {
const ChunkKernels& isa_kernels();
}
#endif

namespace {

bool cpu_runs_avx512() {
#if defined(LAMIFLOW_AVX512_KERNELS) && (defined(__x86_64__) || defined(__i386__))
  // x86-64-v4: F, BW, CD, DQ, VL (libgcc also checks that the OS saves the zmm state).
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
         __builtin_cpu_supports("avx512cd") && __builtin_cpu_supports("avx512dq") &&
         __builtin_cpu_supports("avx512vl");
#else
  return false;
#endif
}

const ChunkKernels* by_name(const std::string& isa) {
#if defined(LAMIFLOW_AVX512_KERNELS)
  if (isa == "avx512") return cpu_runs_avx512() ? &avx512::isa_kernels() : nullptr;
#endif
  if (isa == isa_kernels().isa) return &isa_kernels();
  return nullptr;
}

const ChunkKernels* widest() {
  const ChunkKernels* k = by_name("avx512");
  return k ? k : &isa_kernels();
}

std::atomic<const ChunkKernels*> g_selected{nullptr};

const ChunkKernels* resolve(const std::string& isa, const char* origin) {
  if (isa.empty() || isa == "auto") return widest();
  if (const ChunkKernels* k = by_name(isa)) return k;
  std::string avail;
  for (const auto& a : available_kernel_isas()) avail += (avail.empty() ? "" : ", ") + a;
  throw std::invalid_argument(fmt::format("{} = \"{}\" is not available in this build on this CPU: auto, {}",
                                          origin, isa, avail));
}

}  // namespace

std::vector<std::string> available_kernel_isas() {
  std::vector<std::string> v;
  if (by_name("avx512")) v.emplace_back("avx512");
  v.emplace_back(isa_kernels().isa);
  return v;
}

const ChunkKernels& chunk_kernels() {
  if (const ChunkKernels* k = g_selected.load(std::memory_order_acquire)) return *k;
  static const ChunkKernels* const initial = [] {
    const char* env = std::getenv("LAMIFLOW_KERNEL_ISA");
    return resolve(env ? env : "", "environment variable LAMIFLOW_KERNEL_ISA");
  }();
  const ChunkKernels* none = nullptr;
  g_selected.compare_exchange_strong(none, initial, std::memory_order_acq_rel);
  return *g_selected.load(std::memory_order_acquire);
}

void select_kernel_isa(const std::string& isa) {
  g_selected.store(resolve(isa, "kernel ISA"), std::memory_order_release);
}

}  // namespace lamiflow::kernel
