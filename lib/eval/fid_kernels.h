// The FID's dense kernels behind raw pointers, compiled once per ISA level (baseline, and on x86-64 AVX2+FMA
// and AVX-512; cmake/GhIsa.cmake) and chosen at run time by simd::ActiveIsa(). Why: Eigen without -mavx2 runs
// SSE2 code (4× fewer flops per cycle), and a global -march would change Eigen's struct layouts between
// libraries (see lib/splat/CMakeLists.txt). Each vector ISA's translation unit renames Eigen's namespace, so
// its instantiations are symbols of its own and never replace the generic ones at link time; no Eigen object
// crosses this interface. All matrices are column-major.
#pragma once

#include <cstdint>

namespace gh::eval::kernels {

struct Table {
    const char* isa;
    // The Gram kernel's layout: a panel P (kc rows × d columns, padded with zero columns to a multiple of
    // gram_tile_rows) is packed in strips of gram_strip columns, each strip kc×gram_strip contiguous and
    // 64-byte aligned (row r's gram_strip values at r·gram_strip).
    int gram_strip;
    int gram_tile_rows;
    int gram_tile_cols;
    // acc (d×d column-major; rows i0 ≤ i < i1 of its lower triangle, i0 a multiple of gram_tile_rows)
    // += Pᵀ P. Entries just above the diagonal inside a diagonal tile are written too (ignore them).
    void (*gram_panel)(const double* packed, int64_t kc, int64_t d, int64_t i0, int64_t i1, double* acc);
    // out[:, c0 : c0+nc] = Aᵀ · B[:, c0 : c0+nc] for d×d A, B and out; `lower`: A is lower triangular.
    void (*product_tn)(const double* a, const double* b, int64_t d, int64_t c0, int64_t nc, double* out,
                       bool lower);
    // Eigenvalues (ascending) of the symmetric d×d `a`; false when the solver did not converge.
    bool (*symmetric_eigenvalues)(const double* a, int64_t d, double* values);
    // The two halves of a blocked Householder tridiagonalisation's work on a symmetric m×m matrix A (lower
    // triangle, column-major, leading dimension lda). symv_columns: y += A[:, c0:c1]-part of A·v, i.e. for
    // each column c in [c0, c1), y[c] += A[c:, c]·v[c:] and y[c+1:] += A[c+1:, c]·v[c] (partial products that
    // sum to A·v over a split of the columns). syr2k_columns: A[c0:, c0:c1] −= V[c0:] W[c0:c1]ᵀ + W[c0:]
    // V[c0:c1]ᵀ for m×k V, W (leading dimension ldvw); entries above the diagonal inside the block are
    // written too.
    void (*symv_columns)(const double* a, int64_t lda, int64_t m, const double* v, int64_t c0, int64_t c1,
                         double* y);
    void (*syr2k_columns)(double* a, int64_t lda, int64_t m, const double* v, const double* w, int64_t ldvw,
                          int64_t k, int64_t c0, int64_t c1);
    // The pieces of a blocked bidiagonalisation's work on a column-major matrix A (leading dimension lda):
    // gemv_t_columns: y[c] = A[0:rows, c]·x for c in [c0, c1); gemv_n_rows: y[r0:r1] = A[r0:r1, 0:cols]·x;
    // rank2k_columns: A[0:rows, c0:c1] −= P1 Q1[c0:c1]ᵀ + P2 Q2[c0:c1]ᵀ for rows×k P1, P2 and Q1, Q2 whose
    // rows c0…c1 are used (all four with leading dimension ld).
    void (*gemv_t_columns)(const double* a, int64_t lda, int64_t rows, const double* x, int64_t c0,
                           int64_t c1, double* y);
    void (*gemv_n_rows)(const double* a, int64_t lda, int64_t cols, const double* x, int64_t r0, int64_t r1,
                        double* y);
    void (*rank2k_columns)(double* a, int64_t lda, int64_t rows, const double* p1, const double* q1,
                           const double* p2, const double* q2, int64_t ld, int64_t k, int64_t c0, int64_t c1);
    // Singular values (ascending) of the d×d `a`, to an absolute accuracy of a small multiple of ε‖a‖
    // (Householder bidiagonalisation, then the bidiagonal's values); false when the solver did not converge.
    bool (*singular_values)(const double* a, int64_t d, double* values);
    // The lower Cholesky factor L of the symmetric d×d `a` (zeros above the diagonal); false unless `a` is
    // numerically positive definite.
    bool (*cholesky)(const double* a, int64_t d, double* l);
    // A factor B (d×d) with B Bᵀ = `a` up to rounding for a symmetric positive semi-definite `a`, by LDLᵀ
    // with diagonal pivoting (B = Pᵀ L √D, pivots below zero clamped); the smallest and largest pivot go to
    // `min_pivot`, `max_pivot` (a clearly negative pivot means `a` is not PSD).
    void (*semidefinite_factor)(const double* a, int64_t d, double* b, double* min_pivot, double* max_pivot);
};

const Table& Baseline();
#if defined(__x86_64__)
const Table& Avx2();    // only call where the CPU has AVX2 and FMA
const Table& Avx512();  // only call where the CPU has AVX-512
#endif
// The table of the library's ISA level, simd::ActiveIsa(): the best this CPU runs, or $GH_ISA.
const Table& Best();

}  // namespace gh::eval::kernels
