// The element kernels for the build's ISA (LAMIFLOW_ARCH, x86-64-v3 by default).
#include "core/element/isa/chunk_kernels_impl.inl"
