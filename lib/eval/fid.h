// Fréchet Inception Distance between two feature sets (Heusel et al. 2017, Eq. 6):
//   FID = ‖μ1 − μ2‖² + tr Σ1 + tr Σ2 − 2 tr √(Σ1 Σ2),
// in float64 with unbiased (N−1) covariances, matching the scipy reference `calculate_frechet_distance` of
// MDM / T2M (tests/data/eval/fid_golden.npz, scripts/make_fid_golden.py).
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace gh::eval {

using RowMatrixXd = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Mean and unbiased covariance of the rows of X (N×D, N ≥ 2). The covariance is a blocked, centred
// XᵀX (symmetric rank-k updates over row blocks, so memory stays O(D²) beyond X itself).
struct Moments {
    Eigen::VectorXd mean;
    Eigen::MatrixXd cov;
    int64_t count = 0;
};
Moments ComputeMoments(const RowMatrixXd& x);

struct FidResult {
    double fid = 0;
    double mean_term = 0;      // ‖μ1 − μ2‖²
    double trace_sqrt = 0;     // tr √(Σ1 Σ2) (of the regularised covariances when regularised)
    bool regularised = false;  // 1e-6·I was added to both covariances
    double imaginary = 0;  // √(−λ_min) of √Σ1 Σ2 √Σ1 when λ_min < 0: the reference's imaginary part
    bool cholesky = false;  // Σ1 was factored by Cholesky (SqrtMethod)
};

// How Σ1 is factored for the symmetric form (both give a C similar to Σ1 Σ2; see TraceSqrtProduct).
enum class SqrtMethod {
    kAuto,  // kEigen up to kCholeskyFromDim dimensions; above, kCholesky when Σ1 is positive definite
    kEigen,  // B = U √Λ from the eigendecomposition Σ1 = U Λ Uᵀ, i.e. C = √Σ1 Σ2 √Σ1 rotated by U
    kCholesky,  // B = L from Σ1 = L Lᵀ (falls back to kEigen when Σ1 is not numerically positive definite)
};
constexpr int64_t kCholeskyFromDim = 512;

struct FidOptions {
    double eps = 1e-6;            // the reference's offset
    double imaginary_tol = 1e-3;  // the reference's atol on the imaginary diagonal
    bool force_regularise = false;
    SqrtMethod method = SqrtMethod::kAuto;
};

// tr √(Σ1 Σ2) through the symmetric form: with √Σ1 = U √Λ Uᵀ (eigendecomposition, tiny negative λ clamped),
// Σ1 Σ2 is similar to C = Bᵀ Σ2 B, B = U√Λ, symmetric PSD, so tr √(Σ1 Σ2) = Σ √μ_i over C's eigenvalues μ_i.
// With B = L (Cholesky), C = Lᵀ Σ2 L is similar to Σ1 Σ2 as well (Σ1 Σ2 = L (Lᵀ Σ2 L) L⁻¹) and costs a sixth
// of the eigenvector computation at 2048 dimensions (Eigen's eigenvector accumulation is unblocked).
// `imaginary` receives √(−min μ) when some μ < 0 beyond rounding (else 0): the imaginary part scipy's sqrtm
// would show.
double TraceSqrtProduct(const Eigen::MatrixXd& sigma1, const Eigen::MatrixXd& sigma2, double* imaginary,
                        SqrtMethod method = SqrtMethod::kAuto);

// The reference's decision tree, mapped to the symmetric form: the reference retries with eps·I when sqrtm is
// not finite — which with a Schur square root happens on singular products — so we regularise when either
// covariance is singular by construction (N − 1 < D) or `force_regularise`; after that, an imaginary part
// (√ of the most negative eigenvalue of C) above imaginary_tol throws gh::Error as the reference raises.
FidResult FrechetDistance(const Moments& a, const Moments& b, const FidOptions& options = {});

}  // namespace gh::eval
