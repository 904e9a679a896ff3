#include "body/body_model.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "body/pose_io.h"
#include "io/error.h"
#include "io/npz.h"
#include "synthetic_model.h"

namespace gh::body {
namespace {

namespace fs = std::filesystem;
using testing::MakeSyntheticModel;
using testing::SyntheticModelNpz;

Eigen::Vector3d Row(const RowMatrixX3d& m, int r) { return m.row(r).transpose(); }

TEST(Rodrigues, MatchesAngleAxisAndIsExactAtZero) {
    EXPECT_TRUE(AxisAngleToMatrix(Eigen::Vector3d::Zero()).isIdentity(0));
    Eigen::Vector3d r(0.3, -1.2, 0.7);
    Eigen::Matrix3d expected = Eigen::AngleAxisd(r.norm(), r.normalized()).toRotationMatrix();
    EXPECT_TRUE(AxisAngleToMatrix(r).isApprox(expected, 1e-14));
    // 90° about Z maps +X to +Y.
    Eigen::Vector3d y = AxisAngleToMatrix(Eigen::Vector3d(0, 0, M_PI / 2)) * Eigen::Vector3d::UnitX();
    EXPECT_NEAR((y - Eigen::Vector3d::UnitY()).norm(), 0, 1e-15);
}

TEST(PoseBody, RestPoseReproducesTemplateAndJoints) {
    BodyModel m = MakeSyntheticModel();
    PosedBody p = PoseBody(m, BodyPose{});
    EXPECT_LT((p.vertices - m.v_template).cwiseAbs().maxCoeff(), 1e-15);
    for (int k = 0; k < kNumSmplJoints; ++k) EXPECT_LT((Row(p.joints, k) - Row(m.v_template, k)).norm(), 1e-15);
}

TEST(PoseBody, ShoulderRotationMovesTheArmInClosedForm) {
    BodyModel m = MakeSyntheticModel();
    BodyPose pose;
    const double angle = -M_PI / 2.5;  // lower the left arm
    pose.axis_angle[3 * 16 + 2] = angle;
    PosedBody p = PoseBody(m, pose);
    Eigen::Matrix3d r = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitZ()).toRotationMatrix();
    Eigen::Vector3d shoulder = Row(m.v_template, 16);
    for (int k : {18, 20, 22}) {  // elbow, wrist, hand follow the shoulder rigidly
        Eigen::Vector3d expected = shoulder + r * (Row(m.v_template, k) - shoulder);
        EXPECT_LT((Row(p.vertices, k) - expected).norm(), 1e-14) << k;
        EXPECT_LT((Row(p.joints, k) - expected).norm(), 1e-14) << k;
    }
    // The other arm and the legs do not move.
    for (int k : {17, 19, 21, 4, 7}) EXPECT_LT((Row(p.vertices, k) - Row(m.v_template, k)).norm(), 1e-15);
    EXPECT_LT(p.vertices(20, 1), shoulder.y() - 0.3);  // the wrist is now well below the shoulder
}

TEST(PoseBody, BlendsTwoJointTransformsLinearly) {
    BodyModel m = MakeSyntheticModel();
    BodyPose pose;
    pose.axis_angle[3 * 18 + 1] = 0.8;  // bend the left elbow about Y
    PosedBody p = PoseBody(m, pose);
    Eigen::Vector3d v = Row(m.v_template, 24), elbow = Row(m.v_template, 18);
    // Half the vertex follows the elbow's rotation, half the wrist's (which also follows the elbow).
    Eigen::Vector3d rotated = elbow + Eigen::AngleAxisd(0.8, Eigen::Vector3d::UnitY()) * (v - elbow);
    EXPECT_LT((Row(p.vertices, 24) - rotated).norm(), 1e-14);
}

TEST(PoseBody, GlobalOrientAndTranslation) {
    BodyModel m = MakeSyntheticModel();
    BodyPose pose;
    pose.axis_angle[1] = M_PI;  // turn around
    pose.trans = Eigen::Vector3d(1, 2, 3);
    PosedBody p = PoseBody(m, pose);
    Eigen::Vector3d pelvis = Row(m.v_template, 0);
    for (int v = 0; v < m.num_vertices(); ++v) {
        Eigen::Vector3d d = Row(m.v_template, v) - pelvis;
        Eigen::Vector3d expected = pelvis + Eigen::Vector3d(-d.x(), d.y(), -d.z()) + pose.trans;
        EXPECT_LT((Row(p.vertices, v) - expected).norm(), 1e-14) << v;
    }
}

TEST(PoseBody, ShapeBlendShapesMoveJointsToo) {
    BodyModel m = MakeSyntheticModel();
    BodyPose pose;
    pose.betas = {1.0};
    PosedBody p = PoseBody(m, pose);
    for (int v = 0; v < m.num_vertices(); ++v) EXPECT_NEAR(p.vertices(v, 1), 1.1 * m.v_template(v, 1), 1e-14);
    EXPECT_NEAR(p.joints(15, 1), 1.1 * 1.6, 1e-14);
    pose.betas = {1, 2, 3};  // more than the model has
    EXPECT_THROW(PoseBody(m, pose), InputError);
}

TEST(LoadBodyModel, ReadsOfficialLayoutAndDerivesLabels) {
    BodyModel ref = MakeSyntheticModel();
    std::string path = (fs::temp_directory_path() / "gh_synthetic_body.npz").string();
    io::WriteNpz(path, SyntheticModelNpz(ref));
    BodyModel m = LoadBodyModel(path);
    EXPECT_EQ(m.kind, ModelKind::kSmpl);
    EXPECT_EQ(m.num_vertices(), ref.num_vertices());
    EXPECT_EQ(m.parents, ref.parents);
    EXPECT_EQ(m.posedirs.size(), 0);  // all zeros: skipped
    EXPECT_EQ(m.part_labels, ref.part_labels);
    EXPECT_EQ(m.sub_labels[20], kLeftHand);
    EXPECT_EQ(m.sub_labels[8], kRightFoot);
    PosedBody a = PoseBody(m, BodyPose{}), b = PoseBody(ref, BodyPose{});
    EXPECT_LT((a.vertices - b.vertices).cwiseAbs().maxCoeff(), 1e-15);
    fs::remove(path);
}

// Each malformed archive is rejected with the key named.
TEST(LoadBodyModel, RejectsMalformedArchives) {
    BodyModel ref = MakeSyntheticModel();
    std::string path = (fs::temp_directory_path() / "gh_bad_body.npz").string();
    struct Case {
        const char* key;
        io::Array value;  // replacement (an empty shape vector with no data erases the key)
        bool erase;
        const char* expect;
    };
    std::vector<Case> cases = {
        {"v_template", io::Array::From<double>({3, 4}, std::vector<double>(12)), false, "key 'v_template'"},
        {"weights", io::Array(), true, "key 'weights' is missing"},
        {"kintree_table", io::Array::From<int64_t>({2, 3}, {-1, 0, 0, 0, 1, 2}), false, "key 'kintree_table'"},
        {"f", io::Array::From<int64_t>({1, 3}, {0, 1, 999}), false, "key 'f' vertex index 999"},
        {"weights", io::Array::From<double>({26, 24}, std::vector<double>(26 * 24, 0.5)), false,
         "key 'weights' row 0"},
    };
    for (const Case& c : cases) {
        io::Npz npz = SyntheticModelNpz(ref);
        if (c.erase) npz.Erase(c.key);
        else npz.Set(c.key, c.value);
        io::WriteNpz(path, npz);
        try {
            LoadBodyModel(path);
            ADD_FAILURE() << c.key << " accepted";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
            EXPECT_EQ(e.file(), path);
        }
    }
    fs::remove(path);
}

TEST(PosesFromNpz, AcceptsSmplAndSmplHLayouts) {
    io::Npz npz("pose.npz");
    std::vector<float> poses(2 * 156, 0.f);
    poses[3 * 16 + 2] = 0.5f;          // left shoulder of pose 0
    poses[156 + 3 * 22] = 0.9f;        // a finger of pose 1: SMPL-H hands are ignored
    npz.Set("poses", io::Array::From<float>({2, 156}, poses));
    npz.Set("betas", io::Array::From<float>({10}, std::vector<float>(10, 0.25f)));
    npz.Set("trans", io::Array::From<float>({2, 3}, {0, 0, 0, 1, 2, 3}));
    auto out = PosesFromNpz(npz);
    ASSERT_EQ(out.size(), 2u);
    EXPECT_FLOAT_EQ(out[0].axis_angle[3 * 16 + 2], 0.5f);
    EXPECT_EQ(out[1].axis_angle[3 * 22], 0.0);
    EXPECT_EQ(out[1].betas.size(), 10u);
    EXPECT_EQ(out[1].trans, Eigen::Vector3d(1, 2, 3));
}

TEST(PosesFromNpz, RejectsBadShapesAndNaN) {
    io::Npz npz("pose.npz");
    npz.Set("poses", io::Array::From<float>({3, 69}, std::vector<float>(3 * 69)));
    try {
        PosesFromNpz(npz);
        FAIL();
    } catch (const InputError& e) {
        EXPECT_STREQ(e.what(), "pose.npz: key 'poses' has shape (3,69), expected (N,72) or (N,156)");
    }
    std::vector<float> bad(72, 0.f);
    bad[5] = NAN;
    npz.Set("poses", io::Array::From<float>({1, 72}, bad));
    EXPECT_THROW(PosesFromNpz(npz), InputError);
    npz.Set("poses", io::Array::From<float>({2, 72}, std::vector<float>(144)));
    npz.Set("trans", io::Array::From<float>({3, 3}, std::vector<float>(9)));
    EXPECT_THROW(PosesFromNpz(npz), InputError);
}

}  // namespace
}  // namespace gh::body
