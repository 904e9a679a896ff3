// Semantic leakage on constructed pose pairs with known answers, and the provisional penetration summary.
#include "eval/leakage.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "io/error.h"

namespace gh::eval {
namespace {

using Pose = std::array<double, body::kSmplPoseDim>;

void Rotate(Pose& p, int joint, double degrees, const Eigen::Vector3d& axis) {
    const Eigen::Vector3d aa = axis.normalized() * degrees * M_PI / 180.0;
    for (int c = 0; c < 3; ++c) p[3 * joint + c] = aa[c];
}

TEST(RotationAngle, MatchesQuaternionDistance) {
    const Eigen::Vector3d a(0.3, -0.2, 0.5), b(-0.1, 0.4, 0.2);
    const Eigen::Quaterniond qa(Eigen::AngleAxisd(a.norm(), a.normalized()));
    const Eigen::Quaterniond qb(Eigen::AngleAxisd(b.norm(), b.normalized()));
    EXPECT_NEAR(RotationAngleBetween(a, b), qa.angularDistance(qb), 1e-12);
    EXPECT_NEAR(RotationAngleBetween(Eigen::Vector3d(0, 0, 0.2), Eigen::Vector3d(0, 0, 0.5)), 0.3, 1e-12);
    EXPECT_NEAR(RotationAngleBetween(a, a), 0.0, 1e-7);
}

TEST(Leakage, KnownMatrix) {
    Pose zero{};
    zero.fill(0.0);
    // Pair 0 edits the left arm: the left elbow (18) bends 30°, nothing else moves → M[left_arm][left_arm]
    // = 6.
    Pose arm = zero;
    Rotate(arm, 18, 30, {1, 0, 0});
    // Pair 1 edits the head: the neck (12) turns 20°, and the global orientation (0, torso) leaks 10°.
    Pose head = zero;
    Rotate(head, 12, 20, {0, 1, 0});
    Rotate(head, 0, 10, {0, 0, 1});
    // Pair 2 also edits the left arm, and the right wrist (21) leaks 25° → M[left_arm][right_arm] = 25/5/2.
    Pose arm2 = zero;
    Rotate(arm2, 18, 30, {0, 1, 0});
    Rotate(arm2, 21, 25, {1, 1, 0});
    const LeakageResult r =
        SemanticLeakage({zero, zero, zero}, {arm, head, arm2}, {body::kLeftArm, body::kHead, body::kLeftArm});
    EXPECT_EQ(r.pairs[body::kLeftArm], 2);
    EXPECT_EQ(r.pairs[body::kHead], 1);
    EXPECT_NEAR(r.matrix[body::kLeftArm][body::kLeftArm], 6.0, 1e-9);
    EXPECT_NEAR(r.matrix[body::kLeftArm][body::kRightArm], 2.5, 1e-9);
    EXPECT_NEAR(r.matrix[body::kHead][body::kHead], 10.0, 1e-9);
    EXPECT_NEAR(r.matrix[body::kHead][body::kTorso], 2.5, 1e-9);
    EXPECT_NEAR(r.matrix[body::kHead][body::kLeftLeg], 0.0, 1e-9);
    EXPECT_TRUE(std::isnan(r.matrix[body::kTorso][body::kTorso]));
    EXPECT_NEAR(r.diagonal_mean, 8.0, 1e-9);
    EXPECT_NEAR(r.off_diagonal_mean, (2.5 + 2.5) / 10.0, 1e-9);
    EXPECT_THROW(SemanticLeakage({zero}, {arm}, {6}), Error);
}

TEST(Leakage, ReadsNpzWithPartNames) {
    io::Npz npz("pairs.npz");
    std::vector<float> base(2 * 72, 0.0f), edit(2 * 72, 0.0f);
    edit[3 * 15 + 0] = static_cast<float>(M_PI / 6);  // head joint 30°: head part 15°
    npz.Set("poses_base", io::Array::From<float>({2, 72}, base));
    npz.Set("poses_edit", io::Array::From<float>({2, 72}, edit));
    npz.Set("edited_part", io::Array::FromStrings({2}, {"head", "torso"}));
    const LeakageResult r = SemanticLeakageFromNpz(npz);
    EXPECT_NEAR(r.matrix[body::kHead][body::kHead], 15.0, 1e-5);
    EXPECT_NEAR(r.matrix[body::kTorso][body::kTorso], 0.0, 1e-9);
    npz.Set("edited_part", io::Array::FromStrings({2}, {"head", "tail"}));
    try {
        SemanticLeakageFromNpz(npz);
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), "pairs.npz: key 'edited_part' has unknown part 'tail'");
    }
}

TEST(Penetration, MeanMaxAndFractionOfFrames) {
    io::Npz npz("seq.npz");
    npz.Set("penetration", io::Array::From<double>({4}, {0.0, 0.01, -0.02, 0.03}));
    PenetrationResult r = PenetrationStats(npz);
    EXPECT_NEAR(r.mean, 0.005, 1e-15);
    EXPECT_DOUBLE_EQ(r.max, 0.03);
    EXPECT_DOUBLE_EQ(r.fraction_frames, 0.5);
    npz.Set("penetration", io::Array::From<double>({3, 2}, {0, 0, 0, 0.02, 0.01, 0}));
    r = PenetrationStats(npz);
    EXPECT_EQ(r.frames, 3);
    EXPECT_NEAR(r.fraction_frames, 2.0 / 3, 1e-15);
    EXPECT_DOUBLE_EQ(r.max, 0.02);
}

}  // namespace
}  // namespace gh::eval
