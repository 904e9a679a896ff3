#include "simd/isa.h"

#include <cstdlib>

#include "io/error.h"

namespace gh::simd {

namespace {

constexpr const char* kNames[] = {"baseline", "avx2", "avx512"};

Isa ReadActiveIsa() {
    const Isa cpu = CpuIsa();
    const char* env = std::getenv("GH_ISA");
    if (env == nullptr || *env == '\0') return cpu;
    Isa want;
    if (!ParseIsa(env, &want)) {
        throw Error(std::string("GH_ISA=") + env +
                    ": unknown instruction set, expected baseline, avx2 or avx512");
    }
    if (static_cast<int>(want) > static_cast<int>(cpu)) {
        throw Error(std::string("GH_ISA=") + env + ": this CPU does not run it (its best is " + IsaName(cpu) +
                    ")");
    }
    return want;
}

}  // namespace

const char* IsaName(Isa isa) { return kNames[static_cast<int>(isa)]; }

bool ParseIsa(const std::string& name, Isa* isa) {
    for (int i = 0; i < 3; ++i) {
        if (name == kNames[i]) {
            *isa = static_cast<Isa>(i);
            return true;
        }
    }
    return false;
}

Isa CpuIsa() {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
    static const Isa best = [] {
        __builtin_cpu_init();
        const bool avx2 = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
        const bool avx512 = avx2 && __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
                            __builtin_cpu_supports("avx512vl");
        return avx512 ? Isa::kAvx512 : avx2 ? Isa::kAvx2 : Isa::kBaseline;
    }();
    return best;
#else
    return Isa::kBaseline;
#endif
}

Isa ActiveIsa() {
    // A throwing initialiser leaves the static unset: every call with a bad GH_ISA throws again.
    static const Isa active = ReadActiveIsa();
    return active;
}

}  // namespace gh::simd
