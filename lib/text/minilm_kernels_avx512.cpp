// AVX-512 build of the MiniLM kernels (x86-64 only; GH_ISA_FLAGS_AVX512, cmake/GhIsa.cmake; chosen at run
// time, see MiniLmIsa()).
#if !defined(__AVX512F__)
#error "minilm_kernels_avx512.cpp needs the AVX-512 flags of cmake/GhIsa.cmake"
#endif
#define GH_MINILM_TABLE Avx512
#define GH_MINILM_ISA_NAME "avx512"
#define GH_MINILM_EIGEN_NS EigenMiniLmAvx512
#include "text/minilm_kernels.inc"
