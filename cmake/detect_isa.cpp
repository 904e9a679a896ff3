// Configure-time probe (cmake/GhIsa.cmake): prints the best ISA level this CPU runs, by lib/simd's own
// detection (compiled in here, so there is one detection code).
#include <cstdio>

#include "../lib/simd/isa.cpp"

int main() {
    std::puts(gh::simd::IsaName(gh::simd::CpuIsa()));
    return 0;
}
