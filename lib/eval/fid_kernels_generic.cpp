// Baseline ISA (the project's default flags, SSE2 on x86-64): shares Eigen's symbols with the other
// libraries.
#define GH_FID_TABLE Generic
#define GH_FID_ISA_NAME "generic"
#include <cstdlib>
#include <cstring>

#include "eval/fid_kernels.inc"

namespace gh::eval::kernels {

const Table& Best() {
    static const Table* best = [] {
        const char* force = std::getenv("GH_FID_ISA");
        if (force && std::strcmp(force, "generic") == 0) return &Generic();
#if defined(__x86_64__) && defined(__GNUC__)
        __builtin_cpu_init();
        const bool avx512 = __builtin_cpu_supports("avx512f");
        const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
        if (force && std::strcmp(force, "avx2") == 0 && avx2) return &Avx2();
        if (avx512 && !(force && std::strcmp(force, "avx2") == 0)) return &Avx512();
        if (avx2) return &Avx2();
#endif
        return &Generic();
    }();
    return *best;
}

}  // namespace gh::eval::kernels
