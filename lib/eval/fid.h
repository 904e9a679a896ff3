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
    double imaginary = 0;      // √(−λ_min) of Σ1 Σ2 when λ_min < 0: the reference's imaginary part
    bool singular_values = false;  // tr √ came from the singular values of B2ᵀ B1 (SqrtMethod)
};

// How tr √(Σ1 Σ2) is taken from M = B2ᵀ B1, Σk = Bk Bkᵀ (see TraceSqrtProduct).
enum class SqrtMethod {
    // kSingularValues up to kExactUpToDim dimensions; above, kEigenvalues when its error estimate is below
    // kFastPathTolerance of the FID, else kSingularValues.
    kAuto,
    kSingularValues,  // Σ σ_i(M): absolute error ≈ ε‖M‖ = ε‖Σ‖, the accurate path
    kEigenvalues,  // Σ √μ_i over the eigenvalues of C = Mᵀ M: error ≈ ε‖C‖ / √μ_i, the fast path
};
constexpr int64_t kExactUpToDim = 512;
constexpr double kFastPathTolerance = 1e-9;

struct FidOptions {
    double eps = 1e-6;            // the reference's offset
    double imaginary_tol = 1e-3;  // the reference's atol on the imaginary diagonal
    bool force_regularise = false;
    SqrtMethod method = SqrtMethod::kAuto;
};

// tr √(Σ1 Σ2) from square-root factors Σk = Bk Bkᵀ (Cholesky; pivoted LDLᵀ, B = Pᵀ L √D, when Σk is only
// semi-definite): Σ1 Σ2 = B1 (B1ᵀ B2 B2ᵀ) B1⁻¹ is similar to Mᵀ M with M = B2ᵀ B1 (also when B1 is singular,
// by continuity), so tr √(Σ1 Σ2) = Σ σ_i(M), the nuclear norm of M. The singular values of M carry an
// absolute error ≈ ε‖Σ‖; going through the eigenvalues of Mᵀ M (or of √Σ1 Σ2 √Σ1, the form this replaced)
// squares the condition number, and √ of a rounding-level eigenvalue costs √(ε)‖Σ‖^½ — the digits the
// earlier form lost on nearly identical sets with a wide spectrum (tests/data/eval/fid_hard_golden.npz).
// `imaginary` receives √(−min μ) when Σ1 Σ2 has an eigenvalue μ < 0 beyond rounding, i.e. a covariance is
// not positive semi-definite (else 0): the imaginary part scipy's sqrtm would show.
double TraceSqrtProduct(const Eigen::MatrixXd& sigma1, const Eigen::MatrixXd& sigma2, double* imaginary,
                        SqrtMethod method = SqrtMethod::kAuto);

// The reference's decision tree, mapped to the symmetric form: the reference retries with eps·I when sqrtm is
// not finite — which with a Schur square root happens on singular products — so we regularise when either
// covariance is singular by construction (N − 1 < D) or `force_regularise`; after that, an imaginary part
// (√ of the most negative eigenvalue of C) above imaginary_tol throws gh::Error as the reference raises.
FidResult FrechetDistance(const Moments& a, const Moments& b, const FidOptions& options = {});

}  // namespace gh::eval
