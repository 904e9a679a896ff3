// T2M protocol metrics on constructed embeddings with known answers.
#include "eval/t2m.h"

#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "io/error.h"

namespace gh::eval {
namespace {

TEST(RPrecision, IdenticalEmbeddingsRankFirst) {
    RowMatrixXd t(64, 3);
    for (int i = 0; i < 64; ++i) t.row(i) << i, 2.0 * i, -i;
    const RPrecisionResult r = RPrecision(t, t, 32, 0);
    EXPECT_EQ(r.batches, 2);
    for (double v : r.top) EXPECT_DOUBLE_EQ(v, 1.0);
    EXPECT_DOUBLE_EQ(r.matching_score, 0.0);
}

TEST(RPrecision, OwnMotionSecondNearestExceptTheFirst) {
    // Texts at 10 i, motions at 10 i + 6: text i is 4 from motion i−1 and 6 from its own, so only text 0
    // ranks its own motion first. One batch of exactly 32: the shuffle cannot change its members.
    RowMatrixXd t(32, 1), m(32, 1);
    for (int i = 0; i < 32; ++i) {
        t(i, 0) = 10.0 * i;
        m(i, 0) = 10.0 * i + 6.0;
    }
    for (uint64_t seed : {0u, 1u, 7u}) {
        const RPrecisionResult r = RPrecision(t, m, 32, seed);
        EXPECT_DOUBLE_EQ(r.top[0], 1.0 / 32);
        EXPECT_DOUBLE_EQ(r.top[1], 1.0);
        EXPECT_DOUBLE_EQ(r.top[2], 1.0);
        EXPECT_DOUBLE_EQ(r.matching_score, 6.0);
    }
}

TEST(RPrecision, DropsTheLastPartialBatchAndRejectsTooFew) {
    RowMatrixXd t = RowMatrixXd::Random(70, 4);
    EXPECT_EQ(RPrecision(t, t, 32, 0).batches, 2);
    EXPECT_THROW(RPrecision(t.topRows(31), t.topRows(31), 32, 0), Error);
    EXPECT_THROW(RPrecision(t, t.leftCols(3), 32, 0), Error);
}

TEST(Diversity, OrthonormalPointsAreSqrtTwoApart) {
    const RowMatrixXd x = 3.0 * RowMatrixXd::Identity(1000, 1000);
    const DiversityResult r = Diversity(x, 300, 4);
    EXPECT_EQ(r.pairs, 300);
    // Every pair of distinct rows is 3√2 apart; a draw pairing a row with itself (p ≈ 1/1000 each) gives 0.
    EXPECT_LE(r.value, 3.0 * std::sqrt(2.0) + 1e-12);
    EXPECT_GE(r.value, 3.0 * std::sqrt(2.0) * (1 - 5.0 / 300));
    EXPECT_EQ(Diversity(x, 300, 4).value, r.value);  // seeded
    EXPECT_EQ(Diversity(x.topRows(50), 300, 4).pairs, 50);
    EXPECT_DOUBLE_EQ(Diversity(RowMatrixXd::Ones(20, 5), 300, 1).value, 0.0);
}

TEST(Multimodality, ZeroWithinIdenticalSamplesAndLinearInScale) {
    RowMatrixXd x(40, 8);
    std::vector<int64_t> group(40);
    for (int i = 0; i < 40; ++i) {
        group[i] = i / 10;
        x.row(i).setConstant(static_cast<double>(group[i]));  // texts far apart, samples identical
    }
    const MultimodalityResult flat = Multimodality(x, group, 10, 0);
    EXPECT_DOUBLE_EQ(flat.value, 0.0);
    EXPECT_EQ(flat.texts, 4);
    EXPECT_EQ(flat.pairs_per_text, 10);

    const RowMatrixXd y = RowMatrixXd::Random(40, 8);
    const double base = Multimodality(y, group, 10, 3).value;
    EXPECT_GT(base, 0.0);
    EXPECT_NEAR(Multimodality(2.5 * y, group, 10, 3).value, 2.5 * base, 1e-12);
    // Adding a per-text offset changes nothing: only within-text distances count.
    RowMatrixXd shifted = y;
    for (int i = 0; i < 40; ++i) shifted.row(i).array() += 100.0 * group[i];
    EXPECT_NEAR(Multimodality(shifted, group, 10, 3).value, base, 1e-9);
    std::vector<int64_t> singles(40);
    std::iota(singles.begin(), singles.end(), 0);  // one sample per text: nothing to compare
    EXPECT_THROW(Multimodality(y, singles, 10, 0), Error);
}

}  // namespace
}  // namespace gh::eval
