// Adam against the closed form of Kingma & Ba's Algorithm 1, evaluated in double precision.
#include "optim/adam.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "io/error.h"

namespace gh::optim {
namespace {

TEST(Adam, FirstStepIsLearningRateTimesSign) {
    // m̂ = g and v̂ = g² after one step, so the update is lr·g/(|g| + ε) = lr·sign(g).
    Adam adam;
    adam.AddGroup("x", 1, 4, 0.1);
    std::vector<float> x = {1, 2, 3, 4}, g = {0.5f, -2e-3f, 7.0f, -1e3f};
    adam.Step({x.data()}, {g.data()});
    EXPECT_FLOAT_EQ(x[0], 0.9f);
    EXPECT_FLOAT_EQ(x[1], 2.1f);
    EXPECT_FLOAT_EQ(x[2], 2.9f);
    EXPECT_FLOAT_EQ(x[3], 4.1f);
}

TEST(Adam, MatchesTheTextbookUpdateOverManySteps) {
    const double lr = 0.03, b1 = 0.9, b2 = 0.99, eps = 1e-8;
    Adam adam({b1, b2, eps});
    adam.AddGroup("a", 3, 2, lr);
    adam.AddGroup("frozen", 1, 1, 0.0);
    std::vector<float> x(6), frozen = {5}, frozen_grad = {1};
    std::vector<double> ref(6), m(6, 0), v(6, 0);
    std::mt19937_64 rng(7);
    std::normal_distribution<double> normal;
    for (int i = 0; i < 6; ++i) ref[i] = x[i] = static_cast<float>(normal(rng));
    for (int t = 1; t <= 200; ++t) {
        std::vector<float> g(6);
        for (int i = 0; i < 6; ++i)
            g[i] = static_cast<float>(2 * x[i] + 0.1 * normal(rng));  // ∇ of x² + noise
        for (int i = 0; i < 6; ++i) {
            m[i] = b1 * m[i] + (1 - b1) * g[i];
            v[i] = b2 * v[i] + (1 - b2) * double(g[i]) * g[i];
            const double mh = m[i] / (1 - std::pow(b1, t)), vh = v[i] / (1 - std::pow(b2, t));
            ref[i] -= lr * mh / (std::sqrt(vh) + eps);
        }
        adam.Step({x.data(), frozen.data()}, {g.data(), frozen_grad.data()});
        for (int i = 0; i < 6; ++i) ASSERT_NEAR(x[i], ref[i], 2e-5) << "step " << t << " value " << i;
    }
    EXPECT_EQ(frozen[0], 5.0f);  // learning rate 0: untouched
    EXPECT_EQ(adam.steps(), 200);
}

TEST(Adam, ReindexKeepsMomentsWithTheirRows) {
    Adam adam;
    adam.AddGroup("p", 3, 1, 0.1);
    std::vector<float> x = {0, 0, 0}, g = {1, 2, 3};
    adam.Step({x.data()}, {g.data()});
    adam.Reindex({1, 0, 1}, 2);
    ASSERT_EQ(adam.rows(0), 4);
    const auto& m = adam.FirstMoment(0);
    EXPECT_FLOAT_EQ(m[0], 0.1f);
    EXPECT_FLOAT_EQ(m[1], 0.3f);
    EXPECT_EQ(m[2], 0.0f);
    EXPECT_EQ(m[3], 0.0f);
    EXPECT_THROW(adam.Reindex({1}, 0), Error);
}

TEST(Adam, RejectsBadSettings) {
    EXPECT_THROW(Adam({1.0, 0.99, 1e-8}), Error);
    Adam adam;
    EXPECT_THROW(adam.AddGroup("x", 1, 1, -1.0), Error);
    EXPECT_THROW(adam.AddGroup("x", 1, 1, NAN), Error);
}

}  // namespace
}  // namespace gh::optim
