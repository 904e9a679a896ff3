// One ISA's FID kernels; included by fid_kernels_{baseline,avx2,avx512}.cpp with GH_FID_TABLE set and, for
// the vector ISAs, GH_FID_EIGEN_NS: Eigen's namespace is renamed for the whole translation unit, so every
// Eigen template and inline function it instantiates is a symbol of its own. (Otherwise the linker would keep
// one copy of each inline Eigen function for the whole program — SSE2 code here, or AVX code in the other
// libraries.) This file must be the first to include Eigen in its translation unit.
#ifdef GH_FID_EIGEN_NS
#ifdef EIGEN_CORE_H
#error "fid_kernels.inc must include Eigen first in its translation unit"
#endif
#define Eigen GH_FID_EIGEN_NS
#endif
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>

#if defined(__AVX2__)
#include <immintrin.h>  // broadcasts and FMAs of the x86 vector builds; the baseline is portable
#endif

#include <algorithm>

#include "eval/fid_kernels.h"

namespace gh::eval::kernels {
namespace {

using Index = Eigen::Index;
using ColMap = Eigen::Map<const Eigen::MatrixXd>;
using OutMap = Eigen::Map<Eigen::MatrixXd>;

// Register tile of the Gram kernel: kMr vectors of kLanes rows × kNr columns of accumulators (24×8 in 24 zmm
// registers, 12×4 in 12 ymm, 4×4 in 8 xmm), fed by one vector load per kLanes rows and one broadcast per
// column.
#if defined(__AVX512F__)
constexpr int kLanes = 8, kMr = 3, kNr = 8;
#elif defined(__AVX2__)
constexpr int kLanes = 4, kMr = 3, kNr = 4;
#else
constexpr int kLanes = 2, kMr = 2, kNr = 4;
#endif
static_assert(kNr % kLanes == 0, "a tile's columns come from whole strips");
constexpr int kTileRows = kMr * kLanes;
typedef double Vec __attribute__((vector_size(kLanes * sizeof(double))));
typedef double VecU __attribute__((vector_size(kLanes * sizeof(double)), aligned(sizeof(double))));

// A broadcast straight from memory (a load-port µop; `Vec{} + x` would add a vaddsd and a shuffle per
// column).
inline Vec Splat(const double* x) {
#if defined(__AVX512F__)
    return (Vec)_mm512_set1_pd(*x);
#elif defined(__AVX2__)
    return (Vec)_mm256_broadcast_sd(x);
#else
    return Vec{*x, *x};
#endif
}

inline Vec MulAdd(Vec a, Vec b, Vec c) {
#if defined(__AVX512F__)
    return (Vec)_mm512_fmadd_pd((__m512d)a, (__m512d)b, (__m512d)c);
#elif defined(__FMA__)
    return (Vec)_mm256_fmadd_pd((__m256d)a, (__m256d)b, (__m256d)c);
#else
    return a * b + c;
#endif
}

// acc[i : i+kTileRows, j : j+kNr] += Σ_r P[r, i…]ᵀ P[r, j…] over the kc packed rows; P's columns are stored
// in strips of kLanes columns, each strip kc×kLanes contiguous (row r's kLanes values at r·kLanes).
inline void GramTile(const double* packed, int64_t kc, int64_t d, int64_t i, int64_t j, double* acc) {
    const int64_t strip = kc * kLanes;
    const double* a = packed + (i / kLanes) * strip;
    const double* b = packed + (j / kLanes) * strip;
    Vec c[kMr][kNr] = {};
    for (int64_t r = 0; r < kc; ++r) {
        Vec av[kMr];
        for (int m = 0; m < kMr; ++m) av[m] = *reinterpret_cast<const Vec*>(a + m * strip + r * kLanes);
        for (int n = 0; n < kNr; ++n) {
            const Vec bv = Splat(b + (n / kLanes) * strip + r * kLanes + n % kLanes);
            for (int m = 0; m < kMr; ++m) c[m][n] = MulAdd(av[m], bv, c[m][n]);
        }
    }
    if (i + kTileRows <= d && j + kNr <= d) {
        for (int n = 0; n < kNr; ++n) {
            double* col = acc + (j + n) * d + i;
            for (int m = 0; m < kMr; ++m) {
                VecU* out = reinterpret_cast<VecU*>(col + m * kLanes);
                *out = *out + c[m][n];
            }
        }
        return;
    }
    for (int n = 0; n < kNr && j + n < d; ++n) {
        for (int m = 0; m < kMr; ++m) {
            for (int l = 0; l < kLanes && i + m * kLanes + l < d; ++l)
                acc[(j + n) * d + i + m * kLanes + l] += c[m][n][l];
        }
    }
}

void GramPanel(const double* packed, int64_t kc, int64_t d, int64_t i0, int64_t i1, double* acc) {
    // Column strips outermost so one kc×kNr strip of P stays in L1 across the row block's tiles (which stay
    // in L2); tiles wholly above the diagonal are skipped.
    for (int64_t j = 0; j < std::min(i1, d); j += kNr) {
        for (int64_t i = std::max(i0, j / kTileRows * kTileRows); i < i1; i += kTileRows) {
            GramTile(packed, kc, d, i, j, acc);
        }
    }
}

void ProductTn(const double* a, const double* b, int64_t d, int64_t c0, int64_t nc, double* out, bool lower) {
    const Index n = static_cast<Index>(d);
    const ColMap am(a, n, n), bm(b, n, n);
    OutMap o(out, n, n);
    const auto cols = bm.middleCols(static_cast<Index>(c0), static_cast<Index>(nc));
    auto dst = o.middleCols(static_cast<Index>(c0), static_cast<Index>(nc));
    if (lower) {
        dst.noalias() = am.transpose().template triangularView<Eigen::Upper>() * cols;
    } else {
        dst.noalias() = am.transpose() * cols;
    }
}

void SymvColumns(const double* a, int64_t lda, int64_t m, const double* v, int64_t c0, int64_t c1,
                 double* y) {
    const Eigen::Map<const Eigen::VectorXd> vm(v, static_cast<Index>(m));
    Eigen::Map<Eigen::VectorXd> ym(y, static_cast<Index>(m));
    for (int64_t c = c0; c < c1; ++c) {
        const Index len = static_cast<Index>(m - c);
        const Eigen::Map<const Eigen::VectorXd> col(a + c * lda + c, len);
        ym[c] += col.dot(vm.segment(c, len));
        if (len > 1) ym.segment(c + 1, len - 1) += col.tail(len - 1) * vm[c];
    }
}

void Syr2kColumns(double* a, int64_t lda, int64_t m, const double* v, const double* w, int64_t ldvw,
                  int64_t k, int64_t c0, int64_t c1) {
    using Strided = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
    const Strided vm(v, static_cast<Index>(m), static_cast<Index>(k), Eigen::OuterStride<>(ldvw));
    const Strided wm(w, static_cast<Index>(m), static_cast<Index>(k), Eigen::OuterStride<>(ldvw));
    Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> am(a, static_cast<Index>(m), static_cast<Index>(m),
                                                            Eigen::OuterStride<>(lda));
    const Index r = static_cast<Index>(c0), rows = static_cast<Index>(m - c0),
                cols = static_cast<Index>(c1 - c0);
    auto block = am.block(r, r, rows, cols);
    block.noalias() -= vm.middleRows(r, rows) * wm.middleRows(r, cols).transpose();
    block.noalias() -= wm.middleRows(r, rows) * vm.middleRows(r, cols).transpose();
}

void GemvTColumns(const double* a, int64_t lda, int64_t rows, const double* x, int64_t c0, int64_t c1,
                  double* y) {
    const Eigen::Map<const Eigen::VectorXd> xm(x, static_cast<Index>(rows));
    for (int64_t c = c0; c < c1; ++c) {
        y[c] = Eigen::Map<const Eigen::VectorXd>(a + c * lda, static_cast<Index>(rows)).dot(xm);
    }
}

void GemvNRows(const double* a, int64_t lda, int64_t cols, const double* x, int64_t r0, int64_t r1,
               double* y) {
    Eigen::Map<Eigen::VectorXd> ym(y + r0, static_cast<Index>(r1 - r0));
    ym.setZero();
    for (int64_t c = 0; c < cols; ++c) {
        ym += Eigen::Map<const Eigen::VectorXd>(a + c * lda + r0, static_cast<Index>(r1 - r0)) * x[c];
    }
}

void Rank2kColumns(double* a, int64_t lda, int64_t rows, const double* p1, const double* q1, const double* p2,
                   const double* q2, int64_t ld, int64_t k, int64_t c0, int64_t c1) {
    using Strided = Eigen::Map<const Eigen::MatrixXd, 0, Eigen::OuterStride<>>;
    const Index r = static_cast<Index>(rows), nk = static_cast<Index>(k), cols = static_cast<Index>(c1 - c0);
    const Strided p1m(p1, r, nk, Eigen::OuterStride<>(ld)), p2m(p2, r, nk, Eigen::OuterStride<>(ld));
    const Strided q1m(q1 + c0, cols, nk, Eigen::OuterStride<>(ld)),
        q2m(q2 + c0, cols, nk, Eigen::OuterStride<>(ld));
    Eigen::Map<Eigen::MatrixXd, 0, Eigen::OuterStride<>> block(a + c0 * lda, r, cols,
                                                               Eigen::OuterStride<>(lda));
    block.noalias() -= p1m * q1m.transpose();
    block.noalias() -= p2m * q2m.transpose();
}

bool SymmetricEigenvalues(const double* a, int64_t d, double* values) {
    const Index n = static_cast<Index>(d);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(ColMap(a, n, n), Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) return false;
    Eigen::Map<Eigen::VectorXd>(values, n) = es.eigenvalues();
    return true;
}

bool SingularValues(const double* a, int64_t d, double* values) {
    const Index n = static_cast<Index>(d);
    Eigen::Map<Eigen::VectorXd> out(values, n);
    const ColMap am(a, n, n);
    const double scale = am.cwiseAbs().maxCoeff();
    if (!(scale > 0)) {
        out.setZero();
        return scale == 0;
    }
    // Householder bidiagonalisation is backward stable (the σ of a + E, ‖E‖ ≈ ε‖a‖); the bidiagonal B's σ are
    // the non-negative eigenvalues of its Golub–Kahan form, the 2n×2n zero-diagonal tridiagonal with
    // off-diagonal (b11, b12, b22, b23, …, bnn), whose eigenvalues are ±σ.
    const Eigen::internal::UpperBidiagonalization<Eigen::MatrixXd> bid(am / scale);
    const auto& band = bid.bidiagonal();
    // Band storage (Eigen's diagonal() accessors are not const-correct): coeffs(1 + i − j, j) = B(i, j).
    const auto& coeffs = band.coeffs();
    Eigen::VectorXd diag = Eigen::VectorXd::Zero(2 * n), sub(2 * n - 1);
    for (Index i = 0; i < n; ++i) {
        sub[2 * i] = coeffs(1, i);
        if (i + 1 < n) sub[2 * i + 1] = coeffs(0, i + 1);
    }
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es;
    es.computeFromTridiagonal(diag, sub, Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) return false;
    out = scale * es.eigenvalues().tail(n).cwiseMax(0.0);
    return true;
}

bool Cholesky(const double* a, int64_t d, double* l) {
    const Index n = static_cast<Index>(d);
    const Eigen::LLT<Eigen::MatrixXd> llt(ColMap(a, n, n));
    if (llt.info() != Eigen::Success) return false;
    OutMap(l, n, n) = llt.matrixL().toDenseMatrix();
    return true;
}

void SemidefiniteFactor(const double* a, int64_t d, double* b, double* min_pivot, double* max_pivot) {
    const Index n = static_cast<Index>(d);
    const Eigen::LDLT<Eigen::MatrixXd> ldlt(ColMap(a, n, n));
    const Eigen::VectorXd pivots = ldlt.vectorD();
    *min_pivot = pivots.minCoeff();
    *max_pivot = pivots.maxCoeff();
    // a = Pᵀ L D Lᵀ P, so B = Pᵀ L √D.
    Eigen::MatrixXd l = ldlt.matrixL();
    l = l * pivots.cwiseMax(0.0).cwiseSqrt().asDiagonal();
    OutMap(b, n, n) = ldlt.transpositionsP().transpose() * l;
}

}  // namespace

const Table& GH_FID_TABLE() {
    static const Table table{
        GH_FID_ISA_NAME,      kLanes,      kTileRows,         kNr,          GramPanel, ProductTn,
        SymmetricEigenvalues, SymvColumns, Syr2kColumns,      GemvTColumns, GemvNRows, Rank2kColumns,
        SingularValues,       Cholesky,    SemidefiniteFactor};
    return table;
}

}  // namespace gh::eval::kernels
