// Built-in pose features and the Part-FID joint subsets.
#include "eval/features.h"

#include <gtest/gtest.h>

#include <random>
#include <set>

#include "eval/fid.h"

namespace gh::eval {
namespace {

TEST(PartJoints, PartitionTheSmplJointsAsTheBodyModuleDoes) {
    std::set<int> seen;
    for (int p = 0; p < body::kNumParts; ++p) {
        for (int j : kPartJoints[p]) {
            EXPECT_TRUE(seen.insert(j).second) << "joint " << j << " twice";
            EXPECT_EQ(body::kSmplJointPart[j], p) << "joint " << j;
        }
    }
    EXPECT_EQ(seen.size(), 24u);
    EXPECT_EQ(kPartJoints[body::kHead], (std::vector<int>{12, 15}));
    EXPECT_EQ(kPartJoints[body::kLeftArm], (std::vector<int>{13, 16, 18, 20, 22}));
}

TEST(PoseFeatures, RestPoseIsRootRelativeRestJointsAndIgnoresBetas) {
    const body::BodyModel model = body::LoadBodyModel(body::ResolveBodyModelPath(""));
    body::BodyPose rest, tall;
    tall.betas = {2.0, -1.0};
    tall.trans = Eigen::Vector3d(1, 2, 3);
    const RowMatrixXd f = PoseFeatures({rest, tall}, model);
    ASSERT_EQ(f.rows(), 2);
    ASSERT_EQ(f.cols(), 72);
    const body::RowMatrixX3d j = body::PoseBody(model, rest).smpl_joints();
    for (int k = 0; k < 24; ++k) {
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(f(0, 3 * k + c), j(k, c) - j(0, c), 1e-12);
    }
    EXPECT_EQ(f.row(0), f.row(1));  // zero betas, zero trans by design
    EXPECT_EQ(f.block(0, 0, 1, 3).norm(), 0.0);
    // The head is above the pelvis (Y up).
    EXPECT_GT(f(0, 3 * 15 + 1), 0.3);
}

TEST(PoseFeatures, JointsKeyGivesTheSameLayout) {
    std::vector<double> joints(2 * 72);
    for (size_t i = 0; i < joints.size(); ++i) joints[i] = 0.01 * static_cast<double>(i);
    const RowMatrixXd f = RootRelativeJoints(joints, 2);
    EXPECT_DOUBLE_EQ(f(1, 3 * 5 + 2), joints[72 + 17] - joints[72 + 2]);
}

TEST(PartFid, OnlyTheChangedPartDiffers) {
    std::mt19937_64 rng(3);
    std::normal_distribution<double> g(0, 0.1);
    RowMatrixXd a(400, 72), b(400, 72);
    for (int64_t i = 0; i < a.size(); ++i) a.data()[i] = g(rng);
    b = a;
    // Move and spread the left arm's joints only.
    for (int j : kPartJoints[body::kLeftArm]) {
        b.middleCols(3 * j, 3) = 1.5 * a.middleCols(3 * j, 3).array() + 0.2;
    }
    for (int p = 0; p < body::kNumParts; ++p) {
        const RowMatrixXd pa = SelectJoints(a, kPartJoints[p]), pb = SelectJoints(b, kPartJoints[p]);
        EXPECT_EQ(pa.cols(), 3 * static_cast<int64_t>(kPartJoints[p].size()));
        const double fid = FrechetDistance(ComputeMoments(pa), ComputeMoments(pb)).fid;
        if (p == body::kLeftArm) {
            // Σb = 2.25 Σa commutes with Σa: FID = ‖0.5 μa + 0.2‖² + (1 + 2.25 − 2·1.5) tr Σa.
            const Moments ma = ComputeMoments(pa);
            const double expected =
                (0.5 * ma.mean.array() + 0.2).matrix().squaredNorm() + 0.25 * ma.cov.trace();
            EXPECT_NEAR(fid, expected, 1e-9 * expected);
        } else {
            EXPECT_NEAR(fid, 0.0, 1e-12) << body::kPartNames[p];
        }
    }
}

}  // namespace
}  // namespace gh::eval
