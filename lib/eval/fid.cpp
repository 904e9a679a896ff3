#include "eval/fid.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "eval/fid_kernels.h"
#include "io/error.h"

namespace gh::eval {
namespace {

// Work is split into a fixed number of pieces that does not depend on the thread count, so the sums (and the
// FID's last bits) are the same on any machine.
constexpr int64_t kRowsPerBlock = 512;
constexpr int64_t kMaxChunks = 8;
constexpr int64_t kColsPerTask = 128;

// Y = Aᵀ·(S·A) for symmetric S, computed in fixed column blocks in parallel (Eigen's GEMM is single-threaded
// without OpenMP; two cores halve the two D³ products).
Eigen::MatrixXd CongruenceTransform(const Eigen::MatrixXd& s, const Eigen::MatrixXd& a) {
    const int64_t d = a.cols();
    Eigen::MatrixXd out(d, d);
    const int64_t tasks = (d + kColsPerTask - 1) / kColsPerTask;
    const kernels::Table& k = kernels::Best();
    tbb::parallel_for(int64_t{0}, tasks, [&](int64_t t) {
        const int64_t c0 = t * kColsPerTask, nc = std::min(kColsPerTask, d - c0);
        k.congruence(s.data(), a.data(), d, c0, nc, out.data());
    });
    // Symmetrise: the two halves differ only by rounding.
    return 0.5 * (out + out.transpose());
}

}  // namespace

Moments ComputeMoments(const RowMatrixXd& x) {
    const int64_t n = x.rows(), d = x.cols();
    if (n < 2) throw Error("FID needs at least 2 samples per set, got " + std::to_string(n));
    Moments m;
    m.count = n;
    m.mean = x.colwise().sum().transpose() / static_cast<double>(n);

    // Two passes (mean, then centred products) so large offsets do not cancel catastrophically.
    const int64_t blocks = (n + kRowsPerBlock - 1) / kRowsPerBlock;
    const int64_t chunks = std::min(kMaxChunks, blocks);
    std::vector<Eigen::MatrixXd> partial(static_cast<size_t>(chunks));
    const kernels::Table& k = kernels::Best();
    tbb::parallel_for(int64_t{0}, chunks, [&](int64_t c) {
        Eigen::MatrixXd& acc = partial[static_cast<size_t>(c)];
        acc = Eigen::MatrixXd::Zero(d, d);
        for (int64_t b = c; b < blocks; b += chunks) {
            const int64_t r0 = b * kRowsPerBlock, nr = std::min(kRowsPerBlock, n - r0);
            k.accumulate_gram(x.data() + r0 * d, nr, d, m.mean.data(), acc.data());
        }
    });
    m.cov = std::move(partial[0]);
    for (int64_t c = 1; c < chunks; ++c) m.cov += partial[static_cast<size_t>(c)];
    m.cov = m.cov.selfadjointView<Eigen::Lower>();
    m.cov /= static_cast<double>(n - 1);
    return m;
}

namespace {

double TraceSqrtProductImpl(const Eigen::MatrixXd& sigma1, const Eigen::MatrixXd& sigma2, double* imaginary,
                            SqrtMethod method, bool* used_cholesky) {
    const kernels::Table& k = kernels::Best();
    const int64_t d = sigma1.rows();
    Eigen::VectorXd mu(d);
    Eigen::MatrixXd b(d, d);
    bool cholesky = method == SqrtMethod::kCholesky || (method == SqrtMethod::kAuto && d >= kCholeskyFromDim);
    if (cholesky) cholesky = k.cholesky(sigma1.data(), d, b.data());
    if (!cholesky) {
        Eigen::VectorXd lambda(d);
        Eigen::MatrixXd u(d, d);
        if (!k.symmetric_eigen(sigma1.data(), d, lambda.data(), u.data())) {
            throw Error("FID: eigendecomposition of the first covariance failed");
        }
        // √Σ1 = U √Λ Uᵀ; √Σ1 Σ2 √Σ1 = U (√Λ Uᵀ Σ2 U √Λ) Uᵀ has the eigenvalues of C = Bᵀ Σ2 B with B = U √Λ.
        // Eigenvalues of a PSD covariance below zero are rounding: clamp them.
        b = u * lambda.cwiseMax(0.0).cwiseSqrt().asDiagonal();
    }
    if (used_cholesky) *used_cholesky = cholesky;
    const Eigen::MatrixXd c = CongruenceTransform(sigma2, b);
    if (!k.symmetric_eigen(c.data(), d, mu.data(), nullptr)) {
        throw Error("FID: eigendecomposition of √Σ1 Σ2 √Σ1 failed");
    }
    // Negative eigenvalues within rounding of the largest are noise; beyond it they are the "imaginary part"
    // scipy's sqrtm would return (√ of a negative eigenvalue of Σ1 Σ2).
    const double floor = 64.0 * static_cast<double>(mu.size()) * std::numeric_limits<double>::epsilon() *
                         std::max(std::abs(mu.maxCoeff()), std::abs(mu.minCoeff()));
    if (imaginary) *imaginary = mu.minCoeff() < -floor ? std::sqrt(-mu.minCoeff()) : 0.0;
    return mu.cwiseMax(0.0).cwiseSqrt().sum();
}

}  // namespace

double TraceSqrtProduct(const Eigen::MatrixXd& sigma1, const Eigen::MatrixXd& sigma2, double* imaginary,
                        SqrtMethod method) {
    return TraceSqrtProductImpl(sigma1, sigma2, imaginary, method, nullptr);
}

FidResult FrechetDistance(const Moments& a, const Moments& b, const FidOptions& options) {
    if (a.mean.size() != b.mean.size()) {
        throw Error("FID: feature dimensions differ (" + std::to_string(a.mean.size()) + " vs " +
                    std::to_string(b.mean.size()) + ")");
    }
    const int64_t d = a.mean.size();
    FidResult r;
    r.mean_term = (a.mean - b.mean).squaredNorm();
    r.regularised = options.force_regularise || a.count - 1 < d || b.count - 1 < d;
    Eigen::MatrixXd s1 = a.cov, s2 = b.cov;
    if (r.regularised) {
        s1.diagonal().array() += options.eps;
        s2.diagonal().array() += options.eps;
    }
    r.trace_sqrt = TraceSqrtProductImpl(s1, s2, &r.imaginary, options.method, &r.cholesky);
    if (r.imaginary > options.imaginary_tol) {
        throw Error("FID: imaginary component " + std::to_string(r.imaginary) +
                    " in √(Σ1 Σ2) (a covariance is not positive semi-definite)");
    }
    // As in the reference, the offset enters only the square root, not the traces.
    r.fid = r.mean_term + a.cov.trace() + b.cov.trace() - 2.0 * r.trace_sqrt;
    return r;
}

}  // namespace gh::eval
