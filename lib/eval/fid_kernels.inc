// One ISA's FID kernels; included by fid_kernels_{generic,avx2,avx512}.cpp with GH_FID_TABLE set and, for the
// vector ISAs, GH_FID_EIGEN_NS: Eigen's namespace is renamed for the whole translation unit, so every Eigen
// template and inline function it instantiates is a symbol of its own. (Otherwise the linker would keep one
// copy of each inline Eigen function for the whole program — SSE2 code here, or AVX code in the other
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

#include "eval/fid_kernels.h"

namespace gh::eval::kernels {
namespace {

using Index = Eigen::Index;
using RowMap = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>;
using ColMap = Eigen::Map<const Eigen::MatrixXd>;
using OutMap = Eigen::Map<Eigen::MatrixXd>;

void AccumulateGram(const double* x, int64_t rows, int64_t d, const double* mean, double* acc) {
    const RowMap xs(x, static_cast<Index>(rows), static_cast<Index>(d));
    const Eigen::Map<const Eigen::RowVectorXd> mu(mean, static_cast<Index>(d));
    // Centre into a column-major d×rows block so the rank-k update reads it contiguously.
    const Eigen::MatrixXd centred = (xs.rowwise() - mu).transpose();
    OutMap out(acc, static_cast<Index>(d), static_cast<Index>(d));
    out.selfadjointView<Eigen::Lower>().rankUpdate(centred);
}

void ProductTn(const double* a, const double* b, int64_t d, int64_t c0, int64_t nc, double* out) {
    const Index n = static_cast<Index>(d);
    const ColMap am(a, n, n), bm(b, n, n);
    OutMap o(out, n, n);
    o.middleCols(static_cast<Index>(c0), static_cast<Index>(nc)).noalias() =
        am.transpose() * bm.middleCols(static_cast<Index>(c0), static_cast<Index>(nc));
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
    static const Table table{GH_FID_ISA_NAME, AccumulateGram,     ProductTn, SymmetricEigenvalues,
                             SingularValues,  Cholesky,          SemidefiniteFactor};
    return table;
}

}  // namespace gh::eval::kernels
