// Baseline build of the MiniLM kernels (the project's flags: SSE2 on x86-64, NEON on aarch64): shares Eigen's
// symbols with the other libraries. Also PackWeights and Find(), the choice among the builds.
#define GH_MINILM_TABLE Baseline
#define GH_MINILM_ISA_NAME "baseline"
#include <cstring>

#include "simd/isa.h"
#include "text/minilm_kernels.inc"

namespace gh::text::kernels {

void PackWeights(const float* w, int64_t out, int64_t in, float* packed) {
    for (int64_t p = 0; p < out / kPanel; ++p) {
        for (int64_t k = 0; k < in; ++k) {
            float* dst = packed + (p * in + k) * kPanel;
            for (int64_t j = 0; j < kPanel; ++j) dst[j] = w[(p * kPanel + j) * in + k];
        }
    }
}

const Table* Find(const char* isa) {
    // "generic": the baseline's name before lib/simd (kept for callers of SetMiniLmIsa).
    if (std::strcmp(isa, "baseline") == 0 || std::strcmp(isa, "generic") == 0) return &Baseline();
#if defined(__x86_64__)
    simd::Isa level;
    if (!simd::ParseIsa(isa, &level) || !simd::Allowed(level)) return nullptr;
    return level == simd::Isa::kAvx512 ? &Avx512() : &Avx2();
#else
    return nullptr;
#endif
}

}  // namespace gh::text::kernels
