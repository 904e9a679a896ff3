// AVX2 + FMA build of the splat kernels, 8 lanes (x86-64 only; GH_ISA_FLAGS_AVX2, cmake/GhIsa.cmake).
#if !defined(__AVX2__) || !defined(__FMA__)
#error "kernels_avx2.cpp needs the AVX2 flags of cmake/GhIsa.cmake"
#endif
#define GH_SPLAT_ISA avx2
#define GH_LANES 8
#define GH_SPLAT_PROJECT 1
#include "splat/kernels.inc"
