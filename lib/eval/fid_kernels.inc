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

void Congruence(const double* s, const double* a, int64_t d, int64_t c0, int64_t nc, double* out) {
    const Index n = static_cast<Index>(d);
    const ColMap sm(s, n, n), am(a, n, n);
    OutMap o(out, n, n);
    const Eigen::MatrixXd sa = sm * am.middleCols(static_cast<Index>(c0), static_cast<Index>(nc));
    o.middleCols(static_cast<Index>(c0), static_cast<Index>(nc)).noalias() = am.transpose() * sa;
}

bool SymmetricEigen(const double* a, int64_t d, double* values, double* vectors) {
    const Index n = static_cast<Index>(d);
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(
        ColMap(a, n, n), vectors ? Eigen::ComputeEigenvectors : Eigen::EigenvaluesOnly);
    if (es.info() != Eigen::Success) return false;
    Eigen::Map<Eigen::VectorXd>(values, n) = es.eigenvalues();
    if (vectors) OutMap(vectors, n, n) = es.eigenvectors();
    return true;
}

bool Cholesky(const double* a, int64_t d, double* l) {
    const Index n = static_cast<Index>(d);
    const Eigen::LLT<Eigen::MatrixXd> llt(ColMap(a, n, n));
    if (llt.info() != Eigen::Success) return false;
    OutMap(l, n, n) = llt.matrixL().toDenseMatrix();
    return true;
}

}  // namespace

const Table& GH_FID_TABLE() {
    static const Table table{GH_FID_ISA_NAME, AccumulateGram, Congruence, SymmetricEigen, Cholesky};
    return table;
}

}  // namespace gh::eval::kernels
