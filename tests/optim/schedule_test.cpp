#include "optim/schedule.h"

#include <gtest/gtest.h>

#include <cmath>

#include "io/error.h"

namespace gh::optim {
namespace {

TEST(Schedule, LinearHoldsThenInterpolatesThenHolds) {
    const Schedule s =
        Schedule::Linear(500, 0.98, 0.5, 1000);  // threestudio's max_step [500, 0.98, 0.5, 1000]
    EXPECT_DOUBLE_EQ(s.At(0), 0.98);
    EXPECT_DOUBLE_EQ(s.At(500), 0.98);
    EXPECT_DOUBLE_EQ(s.At(750), 0.74);
    EXPECT_DOUBLE_EQ(s.At(1000), 0.5);
    EXPECT_DOUBLE_EQ(s.At(5000), 0.5);
}

TEST(Schedule, SqrtAnnealsFasterEarly) {
    const Schedule s = Schedule::Sqrt(0, 0.98, 0.02, 4000);
    EXPECT_DOUBLE_EQ(s.At(0), 0.98);
    EXPECT_NEAR(s.At(1000), 0.98 - 0.96 * 0.5, 1e-12);  // √(1/4) = 1/2 of the way after a quarter
    EXPECT_DOUBLE_EQ(s.At(4000), 0.02);
}

TEST(Schedule, ParsesAndRejects) {
    EXPECT_DOUBLE_EQ(Schedule::Parse("0.5", "--t-max").At(123), 0.5);
    const Schedule l = Schedule::Parse("linear:0:1:0:10", "--t-max");
    EXPECT_EQ(l.kind, Schedule::Kind::kLinear);
    EXPECT_DOUBLE_EQ(l.At(5), 0.5);
    EXPECT_EQ(Schedule::Parse("sqrt:0:1:0:10", "x").kind, Schedule::Kind::kSqrt);
    for (const char* bad : {"", "abc", "linear:0:1:0", "linear:10:1:0:5", "cubic:0:1:0:10",
                            "linear:0.5:1:0:10", "nan", "1e999"}) {
        EXPECT_THROW(Schedule::Parse(bad, "--t-max"), UsageError) << bad;
    }
}

TEST(Schedule, ExponentialDecayIsLogLinear) {
    EXPECT_DOUBLE_EQ(ExponentialDecay(1e-2, 1e-4, 0, 100), 1e-2);
    EXPECT_NEAR(ExponentialDecay(1e-2, 1e-4, 50, 100), 1e-3, 1e-15);
    EXPECT_DOUBLE_EQ(ExponentialDecay(1e-2, 1e-4, 100, 100), 1e-4);
}

}  // namespace
}  // namespace gh::optim
