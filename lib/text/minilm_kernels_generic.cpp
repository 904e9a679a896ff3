// Baseline ISA (the project's default flags, SSE2 on x86-64): shares Eigen's symbols with the other
// libraries. Also the CPU check behind Find().
#define GH_MINILM_TABLE Generic
#define GH_MINILM_ISA_NAME "generic"
#include <cstring>

#include "text/minilm_kernels.inc"

namespace gh::text::kernels {

namespace {

bool CpuHas(const char* isa) {
#if defined(__x86_64__) && defined(__GNUC__)
    __builtin_cpu_init();
    if (std::strcmp(isa, "avx2") == 0) return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    if (std::strcmp(isa, "avx512") == 0) {
        return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
               __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx2") &&
               __builtin_cpu_supports("fma");
    }
#else
    (void)isa;
#endif
    return false;
}

}  // namespace

void PackWeights(const float* w, int64_t out, int64_t in, float* packed) {
    for (int64_t p = 0; p < out / kPanel; ++p) {
        for (int64_t k = 0; k < in; ++k) {
            float* dst = packed + (p * in + k) * kPanel;
            for (int64_t j = 0; j < kPanel; ++j) dst[j] = w[(p * kPanel + j) * in + k];
        }
    }
}

const Table* Find(const char* isa) {
    if (std::strcmp(isa, "generic") == 0) return &Generic();
    if (std::strcmp(isa, "avx2") == 0) return CpuHas("avx2") ? &Avx2() : nullptr;
    if (std::strcmp(isa, "avx512") == 0) return CpuHas("avx512") ? &Avx512() : nullptr;
    return nullptr;
}

}  // namespace gh::text::kernels
