// AVX-512 build of the FID kernels (compiled with -mavx512f -mavx512dq -mavx2 -mfma; chosen at run time).
#define GH_FID_TABLE Avx512
#define GH_FID_ISA_NAME "avx512"
#define GH_FID_EIGEN_NS EigenAvx512
#include "eval/fid_kernels.inc"
