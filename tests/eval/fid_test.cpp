// FID against the scipy reference (tests/data/eval/fid_golden.npz from scripts/make_fid_golden.py), the
// 60-digit ground truth stored beside it, 50-digit values on hard inputs (fid_hard_golden.npz), and analytic
// cases.
#include "eval/fid.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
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
        // scipy's sqrtm is 1.6e-6 and 2.7e-6 (relative) from the 60-digit value on the near-collinear and
        // exactly rank-deficient cases, so it is only a 5e-6 reference there; the exact value is 1e-11 here.
        const bool singular = names[i] == "near_collinear" || names[i] == "rank_deficient";
        EXPECT_NEAR(r.fid, scipy, (singular ? 5e-6 : 1e-6) * std::abs(scipy));
        EXPECT_NEAR(r.fid, exact[i], 1e-11 * std::abs(exact[i]));
        EXPECT_EQ(r.imaginary, 0.0);
    }
}

INSTANTIATE_TEST_SUITE_P(BothPaths, FidGolden,
                         ::testing::Values(SqrtMethod::kSingularValues, SqrtMethod::kEigenvalues),
                         [](const auto& info) {
                             return info.param == SqrtMethod::kSingularValues ? "SingularValues"
                                                                              : "Eigenvalues";
                         });

// Nearly identical sets with covariance eigenvalues over twelve decades (FID ≈ 1.7e-5 from terms ≈ 1):
// tests/data/eval/fid_hard_golden.npz, 50-digit values from scripts/make_fid_hard_golden.py.
TEST(FidHardGolden, AgreesWithFiftyDigitValue) {
    const io::Npz g = io::ReadNpz(std::string(GH_TEST_DATA) + "/eval/fid_hard_golden.npz");
    const auto names = g.Get("names").Strings();
    const auto exact = g.GetDoubles("fid_exact"), trace = g.GetDoubles("trace_sqrt_exact");
    ASSERT_EQ(names.size(), 2u);
    for (size_t i = 0; i < names.size(); ++i) {
        SCOPED_TRACE(names[i]);
        const RowMatrixXd a = Matrix(g, "a_" + std::to_string(i)), b = Matrix(g, "b_" + std::to_string(i));
        const FidResult r = FrechetDistance(ComputeMoments(a), ComputeMoments(b));
        EXPECT_TRUE(r.singular_values);
        EXPECT_FALSE(r.regularised);
        // Measured 7e-11 to 9e-11 (every ISA): the rounding of tr Σ1 + tr Σ2 − 2 tr √ at the FID's scale.
        EXPECT_NEAR(r.fid, exact[i], 5e-10 * exact[i]);
        EXPECT_NEAR(r.trace_sqrt, trace[i], 1e-14 * trace[i]);
        EXPECT_EQ(r.imaginary, 0.0);
    }
}

// The squared path loses the digits there (√ of eigenvalues of Mᵀ M down to 1e-24); kAuto must notice from
// its error estimate and take the singular values, also above kExactUpToDim.
TEST(Fid, AutoLeavesTheFastPathWhenItsErrorEstimateIsLarge) {
    const int64_t d = kExactUpToDim + 40, n = 3 * d;
    RowMatrixXd z = Gaussian(n, d, 21), w = Gaussian(n, d, 22);
    for (int64_t k = 0; k < d; ++k) {
        const double scale = std::pow(10.0, -6.0 * static_cast<double>(k) / static_cast<double>(d - 1));
        z.col(k) *= scale;
        w.col(k) *= 0.03 * scale;
    }
    const Moments a = ComputeMoments(z), b = ComputeMoments(z + w);
    FidOptions exact;
    exact.method = SqrtMethod::kSingularValues;
    const FidResult ra = FrechetDistance(a, b), re = FrechetDistance(a, b, exact);
    EXPECT_TRUE(ra.singular_values);
    EXPECT_EQ(ra.fid, re.fid);
}

TEST(Fid, AutoKeepsTheFastPathOnWellConditionedSets) {
    const int64_t d = kExactUpToDim + 40;
    const Moments a = ComputeMoments(Gaussian(3 * d, d, 12)), b = ComputeMoments(Gaussian(3 * d, d, 13, 0.1));
    FidOptions exact;
    exact.method = SqrtMethod::kSingularValues;
    const FidResult ra = FrechetDistance(a, b), re = FrechetDistance(a, b, exact);
    EXPECT_FALSE(ra.singular_values);
    EXPECT_TRUE(re.singular_values);
    EXPECT_NEAR(ra.fid, re.fid, kFastPathTolerance * re.fid);
}

TEST(Fid, BothPathsMatchCommutingCovariancesAboveTheBlockedSize) {
    // Diagonal covariances (reflectors that are the identity) in 300 dimensions, where the eigenvalue path's
    // blocked tridiagonalisation runs: FID = Σ (√a_k − √b_k)².
    const int64_t d = 300;
    Moments a, b;
    a.count = b.count = 1000;
    a.mean = b.mean = Eigen::VectorXd::Zero(d);
    Eigen::VectorXd va(d), vb(d);
    double expected = 0;
    for (int64_t k = 0; k < d; ++k) {
        va[k] = 1.0 + 0.01 * static_cast<double>(k);
        vb[k] = 2.0 - 0.003 * static_cast<double>(k);
        expected += std::pow(std::sqrt(va[k]) - std::sqrt(vb[k]), 2);
    }
    a.cov = va.asDiagonal();
    b.cov = vb.asDiagonal();
    for (const SqrtMethod method : {SqrtMethod::kSingularValues, SqrtMethod::kEigenvalues}) {
        FidOptions options;
        options.method = method;
        EXPECT_NEAR(FrechetDistance(a, b, options).fid, expected, 1e-10 * expected);
    }
}

TEST(Fid, SemidefiniteCovarianceIsFactoredByPivotedLdlt) {
    Moments a, b;
    a.count = b.count = 1000;
    a.mean = b.mean = Eigen::Vector3d::Zero();
    a.cov = Eigen::Vector3d(1, 0, 4).asDiagonal();
    b.cov = Eigen::Vector3d(1, 1, 1).asDiagonal();
    for (const SqrtMethod method : {SqrtMethod::kSingularValues, SqrtMethod::kEigenvalues}) {
        FidOptions options;
        options.method = method;
        const FidResult r = FrechetDistance(a, b, options);
        EXPECT_NEAR(r.fid, 0.0 + 1.0 + 1.0, 1e-12);  // (1−1)² + (0−1)² + (2−1)²
        EXPECT_EQ(r.imaginary, 0.0);
    }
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
    // ‖μ‖² + tr Σ (‖μ‖² + tr Σ + tr 4Σ − 2 tr 2Σ), from terms 5× larger. In 12 dimensions (Eigen's solvers)
    // and in 300 (the blocked bidiagonalisation).
    for (const int64_t d : {12, 300}) {
        SCOPED_TRACE(d);
        RowMatrixXd x = Gaussian(3 * d + 1000, d, 6);
        for (int64_t k = 0; k < d; ++k)
            x.col(k) *= std::pow(10.0, 12.0 * static_cast<double>(k) / static_cast<double>(d - 1) - 6.0);
        const Moments mx = ComputeMoments(x);
        const double expected = mx.mean.squaredNorm() + mx.cov.trace();
        FidOptions exact;
        exact.method = SqrtMethod::kSingularValues;
        const FidResult r = FrechetDistance(mx, ComputeMoments(2.0 * x), exact);
        EXPECT_NEAR(r.fid, expected, 1e-13 * expected);
    }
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
    // 64 dimensions (singular values) and, above kExactUpToDim, the eigenvalue path's blocked reduction.
    const RowMatrixXd x = Gaussian(6000, 64, 10), y = Gaussian(5000, 64, 11, 0.2);
    const int64_t d = kExactUpToDim + 40;
    const RowMatrixXd u = Gaussian(3 * d, d, 14), w = Gaussian(3 * d, d, 15, 0.1);
    const double many = Fid(x, y), many_wide = Fid(u, w);
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    EXPECT_EQ(Fid(x, y), many);
    EXPECT_EQ(Fid(u, w), many_wide);
}

}  // namespace
}  // namespace gh::eval
