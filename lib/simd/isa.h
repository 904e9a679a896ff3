// The vector instruction-set level the library's kernels run at: one choice for every module (splat, eval,
// text). Each module builds its kernels once per level in its own translation unit (`*_baseline.cpp` with the
// project's flags, `*_avx2.cpp` / `*_avx512.cpp` with per-file flags, x86-64 only; cmake/GhIsa.cmake) and
// calls the build of ActiveIsa(). The baseline is portable GCC/Clang vector-extension code: SSE2 on x86-64,
// NEON on aarch64. docs/simd.md.
#pragma once

#include <string>

namespace gh::simd {

// Levels in order; each runs everything below it.
enum class Isa : int {
    kBaseline = 0,  // the project's flags: SSE2 on x86-64, NEON on aarch64
    kAvx2 = 1,      // AVX2 + FMA (x86-64)
    kAvx512 = 2,    // AVX-512 F, DQ, VL + AVX2 + FMA (x86-64)
};

// "baseline", "avx2", "avx512": the names GH_ISA, logs and benchmark labels use.
const char* IsaName(Isa isa);
// The level of a name above; false (and *isa unchanged) for any other string.
bool ParseIsa(const std::string& name, Isa* isa);

// The best level this CPU runs (__builtin_cpu_supports on x86-64; kBaseline on every other architecture).
Isa CpuIsa();

// The level the kernels run at: $GH_ISA when set (baseline|avx2|avx512), else CpuIsa(). Read once per
// process. Throws gh::Error when $GH_ISA names an unknown level or one this CPU cannot run, so a forced
// variant never silently runs another one.
Isa ActiveIsa();

// Whether kernels of `isa` may run: isa ≤ ActiveIsa() (tests and benchmarks switching builds in-process).
inline bool Allowed(Isa isa) { return static_cast<int>(isa) <= static_cast<int>(ActiveIsa()); }

}  // namespace gh::simd
