// AVX2 + FMA build of the MiniLM kernels (compiled with -mavx2 -mfma; chosen at run time, see MiniLmIsa()).
#define GH_MINILM_TABLE Avx2
#define GH_MINILM_ISA_NAME "avx2"
#define GH_MINILM_EIGEN_NS EigenMiniLmAvx2
#include "text/minilm_kernels.inc"
