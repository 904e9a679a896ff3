// AVX2 + FMA build of the FID kernels (x86-64 only; GH_ISA_FLAGS_AVX2, cmake/GhIsa.cmake; chosen at run time
// by kernels::Best()).
#if !defined(__AVX2__) || !defined(__FMA__)
#error "fid_kernels_avx2.cpp needs the AVX2 flags of cmake/GhIsa.cmake"
#endif
#define GH_FID_TABLE Avx2
#define GH_FID_ISA_NAME "avx2"
#define GH_FID_EIGEN_NS EigenAvx2
#include "eval/fid_kernels.inc"
