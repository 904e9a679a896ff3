// Baseline build of the FID kernels (the project's flags: SSE2 on x86-64, NEON on aarch64): shares Eigen's
// symbols with the other libraries. Also Best(), the choice among the builds.
#define GH_FID_TABLE Baseline
#define GH_FID_ISA_NAME "baseline"
#include "eval/fid_kernels.inc"
#include "simd/isa.h"

namespace gh::eval::kernels {

const Table& Best() {
    switch (simd::ActiveIsa()) {
#if defined(__x86_64__)
        case simd::Isa::kAvx512:
            return Avx512();
        case simd::Isa::kAvx2:
            return Avx2();
#endif
        default:
            return Baseline();
    }
}

}  // namespace gh::eval::kernels
