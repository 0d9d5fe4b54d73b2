// The element kernels for AVX-512, compiled with -march=x86-64-v4 (core/CMakeLists.txt); used
// only where the CPU has it (core/element/chunk_kernels.cpp).
#if !defined(__AVX512F__)
#error "this file is compiled with -march=x86-64-v4"
#endif
#include "core/element/isa/chunk_kernels_impl.inl"
