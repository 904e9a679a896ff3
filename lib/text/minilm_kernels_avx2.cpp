// AVX2 + FMA build of the MiniLM kernels (x86-64 only; GH_ISA_FLAGS_AVX2, cmake/GhIsa.cmake; chosen at run
// time, see MiniLmIsa()).
#if !defined(__AVX2__) || !defined(__FMA__)
#error "minilm_kernels_avx2.cpp needs the AVX2 flags of cmake/GhIsa.cmake"
#endif
#define GH_MINILM_TABLE Avx2
#define GH_MINILM_ISA_NAME "avx2"
#define GH_MINILM_EIGEN_NS EigenMiniLmAvx2
#include "text/minilm_kernels.inc"
