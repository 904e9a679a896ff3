// AVX-512 build of the splat tile kernels, 16 lanes in 4×4-pixel blocks (x86-64 only; GH_ISA_FLAGS_AVX512,
// cmake/GhIsa.cmake). The projection stays on the 8-lane AVX2 build (its share of a frame is small).
#if !defined(__AVX512F__) || !defined(__AVX512DQ__) || !defined(__AVX512VL__)
#error "kernels_avx512.cpp needs the AVX-512 flags of cmake/GhIsa.cmake"
#endif
#define GH_SPLAT_ISA avx512
#define GH_LANES 16
#define GH_SPLAT_PROJECT 0
#include "splat/kernels.inc"
