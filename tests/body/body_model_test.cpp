#include "body/body_model.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>

#include "body/pose_io.h"
#include "io/error.h"
#include "io/npz.h"
#include "scratch.h"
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
    for (int k = 0; k < kNumSmplJoints; ++k)
        EXPECT_LT((Row(p.joints, k) - Row(m.v_template, k)).norm(), 1e-15);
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
    const fs::path dir = gh::test::ScratchDir("body_model");
    const std::string path = (dir / "synthetic_body.npz").string();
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
    fs::remove_all(dir);
}

// Each malformed archive is rejected with the key named.
TEST(LoadBodyModel, RejectsMalformedArchives) {
    BodyModel ref = MakeSyntheticModel();
    const fs::path dir = gh::test::ScratchDir("body_model");
    const std::string path = (dir / "bad_body.npz").string();
    struct Case {
        const char* key;
        io::Array value;  // replacement (an empty shape vector with no data erases the key)
        bool erase;
        const char* expect;
    };
    std::vector<Case> cases = {
        {"v_template", io::Array::From<double>({3, 4}, std::vector<double>(12)), false, "key 'v_template'"},
        {"weights", io::Array(), true, "key 'weights' is missing"},
        {"kintree_table", io::Array::From<int64_t>({2, 3}, {-1, 0, 0, 0, 1, 2}), false,
         "key 'kintree_table'"},
        {"f", io::Array::From<int64_t>({1, 3}, {0, 1, 999}), false, "key 'f' vertex index 999"},
        {"weights", io::Array::From<double>({26, 24}, std::vector<double>(26 * 24, 0.5)), false,
         "key 'weights' row 0"},
    };
    for (const Case& c : cases) {
        io::Npz npz = SyntheticModelNpz(ref);
        if (c.erase)
            npz.Erase(c.key);
        else
            npz.Set(c.key, c.value);
        io::WriteNpz(path, npz);
        try {
            LoadBodyModel(path);
            ADD_FAILURE() << c.key << " accepted";
        } catch (const InputError& e) {
            EXPECT_NE(std::string(e.what()).find(c.expect), std::string::npos) << e.what();
            EXPECT_EQ(e.file(), path);
        }
    }
    fs::remove_all(dir);
}

// An SMPL-X-like archive: 55 joints (22 body, jaw, two eyes, 2×15 finger joints), one vertex on each joint.
io::Npz SmplxLikeNpz() {
    const int J = 55, V = J;
    std::vector<int64_t> parents(J);
    for (int k = 0; k < 22; ++k) parents[k] = kSmplParents[k];
    parents[22] = parents[23] = parents[24] = 15;  // jaw, eyes
    for (int h = 0; h < 2; ++h)
        for (int f = 0; f < 15; ++f) parents[25 + 15 * h + f] = f % 3 == 0 ? 20 + h : 25 + 15 * h + f - 1;
    BodyModel syn = MakeSyntheticModel();
    std::vector<double> vt(3 * V), w(V * J, 0.0), jr(J * V, 0.0);
    for (int k = 0; k < J; ++k) {
        const int src = k < 22 ? k : (k < 25 ? 15 : (k < 40 ? 22 : 23));
        for (int c = 0; c < 3; ++c)
            vt[3 * k + c] = syn.v_template(src, c) + (k >= 22 ? 0.01 * (k - 21) : 0.0);
        w[k * J + k] = 1;
        jr[k * V + k] = 1;
    }
    io::Npz npz;
    npz.Set("v_template", io::Array::From<double>({V, 3}, vt));
    npz.Set("f", io::Array::From<int32_t>({1, 3}, {0, 1, 2}));
    npz.Set("shapedirs", io::Array::From<double>({V, 3, 1}, std::vector<double>(3 * V, 0.0)));
    npz.Set("J_regressor", io::Array::From<double>({J, V}, jr));
    npz.Set("weights", io::Array::From<double>({V, J}, w));
    std::vector<int64_t> kt(2 * J);
    for (int k = 0; k < J; ++k) kt[k] = parents[k], kt[J + k] = k;
    npz.Set("kintree_table", io::Array::From<int64_t>({2, J}, kt));
    return npz;
}

TEST(LoadBodyModel, SmplxLayoutDrivesTheBodyJointsOnly) {
    const fs::path dir = gh::test::ScratchDir("body_model");
    const std::string path = (dir / "smplx_like.npz").string();
    io::WriteNpz(path, SmplxLikeNpz());
    BodyModel m = LoadBodyModel(path);
    fs::remove_all(dir);
    EXPECT_EQ(m.kind, ModelKind::kSmplX);
    EXPECT_EQ(m.num_joints(), 55);
    EXPECT_EQ(m.smpl_joint[22], 28);  // left middle finger root stands for SMPL's left_hand
    EXPECT_EQ(m.smpl_joint[23], 43);
    EXPECT_EQ(m.part_labels[22], kHead);     // jaw
    EXPECT_EQ(m.part_labels[30], kLeftArm);  // a left finger
    EXPECT_EQ(m.sub_labels[30], kLeftHand);
    EXPECT_EQ(m.sub_labels[45], kRightHand);
    BodyPose pose;
    pose.axis_angle[3 * 16 + 2] = -1.0;  // left shoulder: the fingers follow
    pose.axis_angle[3 * 22 + 0] = 2.0;   // SMPL's left_hand: no SMPL-X joint takes it
    PosedBody p = PoseBody(m, pose);
    Eigen::Vector3d shoulder(m.v_template.row(16));
    Eigen::Matrix3d r = AxisAngleToMatrix(Eigen::Vector3d(0, 0, -1.0));
    for (int k : {18, 20, 25, 28, 39}) {
        Eigen::Vector3d expected = shoulder + r * (Eigen::Vector3d(m.v_template.row(k)) - shoulder);
        EXPECT_LT((Row(p.vertices, k) - expected).norm(), 1e-12) << k;
    }
    EXPECT_LT((Row(p.vertices, 41) - Eigen::Vector3d(m.v_template.row(41))).norm(),
              1e-15);  // right hand at rest
    EXPECT_LT((p.smpl_joints().row(22) - p.joints.row(28)).norm(), 1e-15);
}

// A random 60-vertex model with non-zero posedirs and shapedirs, posed by smplx
// (scripts/make_posedirs_golden.py): checks the pose-feature ordering of the pose blend shapes, which the
// default body (zero posedirs) cannot.
TEST(PoseBody, MatchesSmplxWithPoseBlendShapes) {
    BodyModel m = LoadBodyModel(std::string(GH_TEST_DATA) + "/body/random_smpl.npz");
    ASSERT_GT(m.posedirs.size(), 0);
    io::Npz golden = io::ReadNpz(std::string(GH_TEST_DATA) + "/body/random_smpl_golden.npz");
    std::vector<BodyPose> poses = PosesFromNpz(golden);
    std::vector<double> verts = golden.GetDoubles("vertices"), joints = golden.GetDoubles("joints");
    const int V = m.num_vertices();
    double worst_v = 0, worst_j = 0;
    for (size_t i = 0; i < poses.size(); ++i) {
        PosedBody p = PoseBody(m, poses[i]);
        for (int v = 0; v < V; ++v)
            for (int c = 0; c < 3; ++c)
                worst_v = std::max(worst_v, std::abs(p.vertices(v, c) - verts[(i * V + v) * 3 + c]));
        for (int k = 0; k < kNumSmplJoints; ++k)
            for (int c = 0; c < 3; ++c)
                worst_j = std::max(worst_j, std::abs(p.joints(k, c) - joints[(i * 24 + k) * 3 + c]));
    }
    // smplx adds 1e-8 to every rotation vector before its norm (Rodrigues): agreement is ~1e-7 m, whereas a
    // wrong pose-feature order or transposed posedirs is off by decimetres here.
    EXPECT_LT(worst_v, 1e-6);
    EXPECT_LT(worst_j, 1e-6);
}

// Without pose correctives posedirs is not read; the joints (which never depend on it) are the same.
TEST(LoadBodyModel, WithoutPoseCorrectivesKeepsTheJoints) {
    const std::string path = std::string(GH_TEST_DATA) + "/body/random_smpl.npz";
    const BodyModel full = LoadBodyModel(path), lean = LoadBodyModel(path, /*pose_correctives=*/false);
    ASSERT_GT(full.posedirs.size(), 0);
    EXPECT_EQ(lean.posedirs.size(), 0);
    io::Npz golden = io::ReadNpz(std::string(GH_TEST_DATA) + "/body/random_smpl_golden.npz");
    for (const BodyPose& pose : PosesFromNpz(golden)) {
        const PosedBody a = PoseBody(full, pose), b = PoseBody(lean, pose);
        EXPECT_LT((a.joints - b.joints).cwiseAbs().maxCoeff(), 1e-12);
    }
}

TEST(PosesFromNpz, AcceptsSmplAndSmplHLayouts) {
    io::Npz npz("pose.npz");
    std::vector<float> poses(2 * 156, 0.f);
    poses[3 * 16 + 2] = 0.5f;    // left shoulder of pose 0
    poses[156 + 3 * 22] = 0.9f;  // a finger of pose 1: SMPL-H hands are ignored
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

TEST(SourcePoseComment, RoundTripsExactlyAndRejectsDamage) {
    BodyPose pose;
    for (int i = 0; i < kSmplPoseDim; ++i) pose.axis_angle[i] = std::sin(0.7 * i) / 3.0;
    pose.betas = {0.1, -2.0 / 3.0, 1e-9};
    pose.trans = Eigen::Vector3d(0.25, -1.0 / 7.0, 3.0);
    const std::string line = SourcePoseComment(pose);
    EXPECT_EQ(line.find('\n'), std::string::npos);  // one header line
    const std::optional<BodyPose> back = ParseSourcePoseComment({"generator x", line, "text hi"}, "h.ply");
    ASSERT_TRUE(back.has_value());
    EXPECT_EQ(back->axis_angle, pose.axis_angle);  // bit-exact (%.17g)
    EXPECT_EQ(back->betas, pose.betas);
    EXPECT_EQ(back->trans, pose.trans);
    EXPECT_FALSE(ParseSourcePoseComment({"pose rest"}, "h.ply").has_value());
    BodyPose rest;
    EXPECT_TRUE(ParseSourcePoseComment({SourcePoseComment(rest)}, "h.ply")->betas.empty());
    const std::vector<std::string> damaged = {
        "source_pose axis_angle 1 2 3 betas trans 0 0 0",  // 3 axis-angle values
        line.substr(0, line.find(" trans")),               // no trans
        "source_pose 0.1 axis_angle",                      // a number before any section
        line + " nan",                                     // not finite
        line + " betas 1",                                 // a section twice
    };
    for (const std::string& bad : damaged) {
        try {
            ParseSourcePoseComment({bad}, "h.ply");
            FAIL() << bad;
        } catch (const InputError& e) {
            EXPECT_EQ(e.field(), "comment 'source_pose'") << bad;
            EXPECT_EQ(std::string(e.what()).rfind("h.ply: comment 'source_pose' ", 0), 0u) << e.what();
        }
    }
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
