// AVX-512 build of the MiniLM kernels (compiled with -mavx512f -mavx512dq -mavx512vl -mavx2 -mfma; chosen at
// run time, see MiniLmIsa()).
#define GH_MINILM_TABLE Avx512
#define GH_MINILM_ISA_NAME "avx512"
#define GH_MINILM_EIGEN_NS EigenMiniLmAvx512
#include "text/minilm_kernels.inc"
