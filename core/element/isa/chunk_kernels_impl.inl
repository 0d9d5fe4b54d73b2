// The kernel table of one ISA: included by chunk_kernels_build.cpp (the build's -march) and by
// chunk_kernels_avx512.cpp (-march=x86-64-v4). Every symbol it defines lies in
// lamiflow::kernel::LAMIFLOW_ISA (kernel_common.hpp).
#include "core/element/chunk_kernels.hpp"

namespace lamiflow::kernel {
inline namespace LAMIFLOW_ISA {

#define LAMIFLOW_STR2(x) #x
#define LAMIFLOW_STR(x) LAMIFLOW_STR2(x)

const ChunkKernels& isa_kernels() {
  static const ChunkKernels k{LAMIFLOW_STR(LAMIFLOW_ISA),
                              W,
                              {&suspension_chunk<false, false, false>, &suspension_chunk<false, false, true>,
                               &suspension_chunk<false, true, false>, &suspension_chunk<false, true, true>,
                               &suspension_chunk<true, false, false>, &suspension_chunk<true, false, true>,
                               &suspension_chunk<true, true, false>, &suspension_chunk<true, true, true>},
                              &orthotropic_chunk};
  return k;
}

#undef LAMIFLOW_STR
#undef LAMIFLOW_STR2

}  // namespace LAMIFLOW_ISA
}  // namespace lamiflow::kernel
