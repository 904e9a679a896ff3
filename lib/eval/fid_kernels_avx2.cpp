// AVX2 + FMA build of the FID kernels (compiled with -mavx2 -mfma; chosen at run time by kernels::Best()).
#define GH_FID_TABLE Avx2
#define GH_FID_ISA_NAME "avx2"
#define GH_FID_EIGEN_NS EigenAvx2
#include "eval/fid_kernels.inc"
