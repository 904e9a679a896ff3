// The FID's dense kernels behind raw pointers, compiled three times (generic, AVX2+FMA, AVX-512) and chosen
// at run time. Why: Eigen without -mavx2 runs SSE2 code (4× fewer flops per cycle), and a global -march would
// change Eigen's struct layouts between libraries (see lib/splat/CMakeLists.txt). Each vector ISA's
// translation unit renames Eigen's namespace, so its instantiations are symbols of its own and never replace
// the generic ones at link time; no Eigen object crosses this interface. All matrices are column-major.
#pragma once

#include <cstdint>

namespace gh::eval::kernels {

struct Table {
    const char* isa;
    // acc (d×d, lower triangle) += (X − 1 meanᵀ)ᵀ (X − 1 meanᵀ) for the `rows` rows of X (row-major, d wide).
    void (*accumulate_gram)(const double* x, int64_t rows, int64_t d, const double* mean, double* acc);
    // out[:, c0 : c0+nc] = Aᵀ · B[:, c0 : c0+nc] for d×d A, B and out.
    void (*product_tn)(const double* a, const double* b, int64_t d, int64_t c0, int64_t nc, double* out);
    // Eigenvalues (ascending) of the symmetric d×d `a`; false when the solver did not converge.
    bool (*symmetric_eigenvalues)(const double* a, int64_t d, double* values);
    // Singular values (ascending) of the d×d `a`, to an absolute accuracy of a small multiple of ε‖a‖
    // (Householder bidiagonalisation, then the bidiagonal's values); false when the solver did not converge.
    bool (*singular_values)(const double* a, int64_t d, double* values);
    // The lower Cholesky factor L of the symmetric d×d `a` (zeros above the diagonal); false unless `a` is
    // numerically positive definite.
    bool (*cholesky)(const double* a, int64_t d, double* l);
    // A factor B (d×d) with B Bᵀ = `a` up to rounding for a symmetric positive semi-definite `a`, by LDLᵀ with
    // diagonal pivoting (B = Pᵀ L √D, pivots below zero clamped); the smallest and largest pivot go to
    // `min_pivot`, `max_pivot` (a clearly negative pivot means `a` is not PSD).
    void (*semidefinite_factor)(const double* a, int64_t d, double* b, double* min_pivot, double* max_pivot);
};

const Table& Generic();
const Table& Avx2();    // only call where the CPU has AVX2 and FMA
const Table& Avx512();  // only call where the CPU has AVX-512F
// The fastest table this CPU runs (GH_FID_ISA=generic|avx2|avx512 overrides, for tests and benchmarks).
const Table& Best();

}  // namespace gh::eval::kernels
