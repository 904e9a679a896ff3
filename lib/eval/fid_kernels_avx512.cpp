// AVX-512 build of the FID kernels (x86-64 only; GH_ISA_FLAGS_AVX512, cmake/GhIsa.cmake; chosen at run time
// by kernels::Best()).
#if !defined(__AVX512F__)
#error "fid_kernels_avx512.cpp needs the AVX-512 flags of cmake/GhIsa.cmake"
#endif
#define GH_FID_TABLE Avx512
#define GH_FID_ISA_NAME "avx512"
#define GH_FID_EIGEN_NS EigenAvx512
#include "eval/fid_kernels.inc"
