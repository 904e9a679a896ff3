// FID against the scipy reference (tests/data/eval/fid_golden.npz from scripts/make_fid_golden.py), the
// 60-digit ground truth stored beside it, and analytic cases.
#include "eval/fid.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <numeric>
#include <random>
#include <string>

#include "io/error.h"
#include "io/npz.h"

namespace gh::eval {
namespace {

RowMatrixXd Gaussian(int64_t n, int64_t d, uint64_t seed, double mean = 0, double sd = 1) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(mean, sd);
    RowMatrixXd x(n, d);
    for (int64_t i = 0; i < x.size(); ++i) x.data()[i] = g(rng);
    return x;
}

double Fid(const RowMatrixXd& a, const RowMatrixXd& b) {
    return FrechetDistance(ComputeMoments(a), ComputeMoments(b)).fid;
}

RowMatrixXd Matrix(const io::Npz& npz, const std::string& key) {
    const std::vector<double> v = npz.GetDoubles(key);
    const auto& shape = npz.Get(key).shape;
    return Eigen::Map<const RowMatrixXd>(v.data(), shape[0], shape[1]);
}

class FidGolden : public ::testing::TestWithParam<SqrtMethod> {};

TEST_P(FidGolden, MatchesScipyReferenceAndExactValue) {
    const io::Npz g = io::ReadNpz(std::string(GH_TEST_DATA) + "/eval/fid_golden.npz");
    const auto names = g.Get("names").Strings();
    const auto fid = g.GetDoubles("fid"), offset = g.GetDoubles("fid_offset"),
               exact = g.GetDoubles("fid_exact");
    ASSERT_EQ(names.size(), 7u);
    for (size_t i = 0; i < names.size(); ++i) {
        SCOPED_TRACE(names[i]);
        const RowMatrixXd a = Matrix(g, "a_" + std::to_string(i)), b = Matrix(g, "b_" + std::to_string(i));
        FidOptions options;
        options.method = GetParam();
        const FidResult r = FrechetDistance(ComputeMoments(a), ComputeMoments(b), options);
        // We regularise exactly when a covariance is singular by construction (N − 1 < D).
        EXPECT_EQ(r.regularised, names[i] == "few_samples");
        const double scipy = r.regularised ? offset[i] : fid[i];
        // On exactly / nearly singular covariances √ of the rounding-level eigenvalues is ill-posed (error
        // ~√(ε‖Σ‖) per null direction, different for each ISA's rounding): scipy itself is 1.6e-6 and 2.7e-6
        // from the exact value there; we must be no worse than that.
        const bool singular = names[i] == "near_collinear" || names[i] == "rank_deficient";
        EXPECT_NEAR(r.fid, scipy, (singular ? 5e-6 : 1e-6) * std::abs(scipy));
        EXPECT_NEAR(r.fid, exact[i], (singular ? 3e-6 : 1e-6) * std::abs(exact[i]));
        EXPECT_EQ(r.imaginary, 0.0);
    }
}

INSTANTIATE_TEST_SUITE_P(BothFactorisations, FidGolden,
                         ::testing::Values(SqrtMethod::kEigen, SqrtMethod::kCholesky), [](const auto& info) {
                             return info.param == SqrtMethod::kEigen ? "Eigen" : "Cholesky";
                         });

TEST(Fid, CholeskyAndEigenAgreeOnFullRankSets) {
    const Moments a = ComputeMoments(Gaussian(2000, 600, 12)),
                  b = ComputeMoments(Gaussian(1500, 600, 13, 0.1));
    FidOptions eig, chol;
    eig.method = SqrtMethod::kEigen;
    chol.method = SqrtMethod::kCholesky;
    const FidResult re = FrechetDistance(a, b, eig), rc = FrechetDistance(a, b, chol);
    EXPECT_FALSE(re.cholesky);
    EXPECT_TRUE(rc.cholesky);
    EXPECT_NEAR(re.fid, rc.fid, 1e-9 * re.fid);
    EXPECT_TRUE(FrechetDistance(a, b).cholesky);  // kAuto at 600 dimensions
}

TEST(Fid, CholeskyFallsBackToEigenOnSingularCovariance) {
    Moments a, b;
    a.count = b.count = 1000;
    a.mean = b.mean = Eigen::Vector3d::Zero();
    a.cov = Eigen::Vector3d(1, 0, 4).asDiagonal();
    b.cov = Eigen::Vector3d(1, 1, 1).asDiagonal();
    FidOptions chol;
    chol.method = SqrtMethod::kCholesky;
    const FidResult r = FrechetDistance(a, b, chol);
    EXPECT_FALSE(r.cholesky);
    EXPECT_NEAR(r.fid, 0.0 + 1.0 + 1.0, 1e-12);  // (1−1)² + (0−1)² + (2−1)²
}

TEST(Fid, IdenticalSetsGiveZero) {
    const RowMatrixXd x = Gaussian(500, 32, 1);
    const FidResult r = FrechetDistance(ComputeMoments(x), ComputeMoments(x));
    EXPECT_NEAR(r.fid, 0.0, 1e-9 * ComputeMoments(x).cov.trace());
    EXPECT_FALSE(r.regularised);
}

TEST(Fid, ShiftedMeansGiveSquaredShift) {
    const RowMatrixXd x = Gaussian(400, 24, 2);
    Eigen::RowVectorXd shift(24);
    for (int k = 0; k < 24; ++k) shift[k] = 0.1 * k - 0.7;
    const RowMatrixXd y = x.rowwise() + shift;
    EXPECT_NEAR(Fid(x, y), shift.squaredNorm(), 1e-9 * shift.squaredNorm());
}

TEST(Fid, InvariantToRowAndFeaturePermutations) {
    const RowMatrixXd x = Gaussian(300, 20, 3), y = Gaussian(250, 20, 4, 0.5, 1.5);
    const double base = Fid(x, y);
    std::vector<int> rows(300), cols(20);
    std::iota(rows.begin(), rows.end(), 0);
    std::iota(cols.begin(), cols.end(), 0);
    std::mt19937_64 rng(5);
    std::shuffle(rows.begin(), rows.end(), rng);
    std::shuffle(cols.begin(), cols.end(), rng);
    RowMatrixXd xr = x, xc = x, yc = y;
    for (int i = 0; i < 300; ++i) xr.row(i) = x.row(rows[i]);
    for (int k = 0; k < 20; ++k) {
        xc.col(k) = x.col(cols[k]);
        yc.col(k) = y.col(cols[k]);
    }
    EXPECT_NEAR(Fid(xr, y), base, 1e-10 * base);
    EXPECT_NEAR(Fid(xc, yc), base, 1e-10 * base);
}

TEST(Fid, DiagonalCovariancesIncludingSingularOnes) {
    // Commuting covariances: FID = ‖Δμ‖² + Σ (√a_k − √b_k)², zeros included (rank-deficient Σ).
    Moments a, b;
    a.count = b.count = 1000;
    a.mean = Eigen::Vector3d(0, 0, 1);
    b.mean = Eigen::Vector3d(0, 2, 1);
    a.cov = Eigen::Vector3d(1, 0, 4).asDiagonal();
    b.cov = Eigen::Vector3d(0, 0, 9).asDiagonal();
    EXPECT_NEAR(FrechetDistance(a, b).fid, 4.0 + 1.0 + 0.0 + 1.0, 1e-12);
}

TEST(Fid, IllConditionedCovarianceKeepsAccuracy) {
    // Columns scaled over 12 decades (covariance condition ~1e22, beyond float64): the FID of x and 2x is
    // ‖μ‖² + tr Σ; the cancellation 5 tr Σ − 4 tr √Σ² leaves about 5e-8 relative error (the golden's 7
    // decades agree with scipy to 1e-13).
    RowMatrixXd x = Gaussian(2000, 12, 6);
    for (int k = 0; k < 12; ++k) x.col(k) *= std::pow(10.0, k - 6);
    const Moments mx = ComputeMoments(x);
    // ‖μ‖² + tr Σ + tr 4Σ − 2 tr 2Σ = ‖μ‖² + tr Σ
    const double expected = mx.mean.squaredNorm() + mx.cov.trace();
    EXPECT_NEAR(Fid(x, 2.0 * x), expected, 1e-6 * expected);
}

TEST(Fid, FewerSamplesThanDimensionsIsRegularised) {
    const RowMatrixXd x = Gaussian(10, 40, 7), y = Gaussian(12, 40, 8);
    const FidResult r = FrechetDistance(ComputeMoments(x), ComputeMoments(y));
    EXPECT_TRUE(r.regularised);
    EXPECT_TRUE(std::isfinite(r.fid));
    EXPECT_GT(r.fid, 0.0);
}

TEST(Fid, NotPositiveSemiDefiniteThrowsLikeTheReference) {
    Moments a, b;
    a.count = b.count = 100;
    a.mean = b.mean = Eigen::Vector2d::Zero();
    a.cov = Eigen::Vector2d(1, 1).asDiagonal();
    b.cov = Eigen::Vector2d(1, -0.01).asDiagonal();  // √(−0.01) = 0.1 > 1e-3
    EXPECT_THROW(FrechetDistance(a, b), Error);
}

TEST(Fid, MismatchedDimensionsThrow) {
    EXPECT_THROW(FrechetDistance(ComputeMoments(Gaussian(50, 4, 1)), ComputeMoments(Gaussian(50, 5, 2))),
                 Error);
}

TEST(Moments, BlockedCovarianceMatchesDirectFormula) {
    const RowMatrixXd x = Gaussian(3001, 17, 9, 100.0, 0.01);  // large offset: two-pass centring matters
    const Moments m = ComputeMoments(x);
    const RowMatrixXd c = x.rowwise() - x.colwise().mean();
    const Eigen::MatrixXd direct = (c.transpose() * c) / 3000.0;
    EXPECT_LT((m.cov - direct).cwiseAbs().maxCoeff(), 1e-14);
    EXPECT_LT((m.mean - x.colwise().mean().transpose()).cwiseAbs().maxCoeff(), 1e-12);
}

TEST(Moments, SameBitsForAnyThreadCount) {
    const RowMatrixXd x = Gaussian(6000, 64, 10), y = Gaussian(5000, 64, 11, 0.2);
    const double many = Fid(x, y);
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    EXPECT_EQ(Fid(x, y), many);
}

}  // namespace
}  // namespace gh::eval
