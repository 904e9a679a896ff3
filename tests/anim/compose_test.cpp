#include "anim/compose.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "anim/clip.h"
#include "anim/skinning.h"
#include "body/body_gaussians.h"

namespace gh::anim {
namespace {

const body::BodyModel& DefaultModel() {
    static const body::BodyModel m = body::LoadBodyModel(GH_DATA_DIR "/body/anny_smpl.npz");
    return m;
}

// Gaussians on the surface of a unit cube centred at the origin, n × n per face.
io::GaussianCloud MakeBox(int n) {
    io::GaussianCloud c;
    c.Resize(6 * n * n, 0);
    int64_t i = 0;
    for (int axis = 0; axis < 3; ++axis) {
        for (double side : {-0.5, 0.5}) {
            for (int a = 0; a < n; ++a) {
                for (int b = 0; b < n; ++b, ++i) {
                    Eigen::Vector3d p;
                    p[axis] = side;
                    p[(axis + 1) % 3] = (a + 0.5) / n - 0.5;
                    p[(axis + 2) % 3] = (b + 0.5) / n - 0.5;
                    for (int k = 0; k < 3; ++k) c.means[3 * i + k] = static_cast<float>(p[k]);
                    for (int k = 0; k < 3; ++k) c.log_scales[3 * i + k] = std::log(0.5f / n);
                }
            }
        }
    }
    return c;
}

TEST(ContactRegion, NamesHandsPartsAndRejectsOthers) {
    const body::BodyModel& m = DefaultModel();
    std::vector<uint8_t> mask;
    ASSERT_TRUE(ContactRegion(m, "right hand", &mask));
    for (int v = 0; v < m.num_vertices(); ++v) EXPECT_EQ(mask[v] != 0, m.sub_labels[v] == body::kRightHand);
    ASSERT_TRUE(ContactRegion(m, "Left_Arm", &mask));
    EXPECT_FALSE(ContactRegion(m, "tail", &mask));
}

TEST(MaskWeights, AreEachGaussiansShareOfTheMaskedPixels) {
    // Two opaque-ish Gaussians side by side in front of a frontal camera; the mask covers the image's left
    // half.
    io::GaussianCloud c;
    c.Resize(2, 0);
    c.means = {-0.3f, 0, 0, 0.3f, 0, 0};
    c.log_scales.assign(6, std::log(0.05f));
    c.opacities = {0.f, 0.f};  // sigmoid 0.5
    const splat::Camera cam = splat::OrbitCamera(0, 0, 2, Eigen::Vector3d::Zero(), 40, 64, 64);
    std::vector<float> mask(64 * 64, 0.f);
    for (int y = 0; y < 64; ++y)
        for (int x = 0; x < 32; ++x) mask[y * 64 + x] = 1.f;
    const std::vector<double> w = MaskWeights(c, cam, mask);
    ASSERT_EQ(w.size(), 2u);
    // Seen from the front, −X is on the image's left: Gaussian 0 is covered, Gaussian 1 is not.
    EXPECT_GT(w[0], 10.0);  // Σ_u α_i(u): tens of pixels of α ≤ 0.5
    EXPECT_NEAR(w[1], 0.0, 1e-9);
    // With the whole image masked, Gaussian 1 gets as much as Gaussian 0 did (a mirror image).
    const std::vector<double> all = MaskWeights(c, cam, std::vector<float>(64 * 64, 1.f));
    EXPECT_NEAR(all[1], w[0], 1e-3 * w[0]);
}

TEST(BodySdf, SignAndDistanceOfTheRestBody) {
    const body::BodyModel& m = DefaultModel();
    const body::PosedBody rest = body::PoseBody(m, body::BodyPose{});
    std::vector<double> v(rest.vertices.data(), rest.vertices.data() + rest.vertices.size());
    BodySdf sdf;
    sdf.Build(v, m.faces);
    // The pelvis joint is inside; a point 1 m in front of it is outside by nearly 1 m less the belly.
    const Eigen::Vector3d pelvis = rest.joints.row(0).transpose();
    Eigen::Vector3d g;
    EXPECT_LT(sdf.Distance(pelvis, &g), -0.03);
    const double front = sdf.Distance(pelvis + Eigen::Vector3d(0, 0, 1), &g);
    EXPECT_GT(front, 0.8);
    EXPECT_LT(front, 1.0);
    EXPECT_GT(g.z(), 0.9);  // the gradient points out, toward +Z
}

// A box held below the right palm in the T-pose; the arm lowers to the relaxed pose, where the plain
// (Eq. 14) motion drives the box into the thigh. The optimised motion keeps it out and in contact.
TEST(HeldObject, OptimisationKeepsAHeldBoxOutOfTheBody) {
    const body::BodyModel& m = DefaultModel();
    const body::PosedBody rest = body::PoseBody(m, body::BodyPose{});
    const Eigen::Vector3d center = rest.vertices.colwise().mean().transpose();
    body::BodyGaussianOptions go;
    const io::GaussianCloud human =
        body::BodyToGaussians(m, rest.vertices.rowwise() - center.transpose(), go);
    const BodyRig rig(m, {});
    const GaussianSkinner skinner(rig, human, body::BodyPose{}, center, SkinningMode::kAuto, true, "human");
    RigFrame src;
    rig.Pose(body::BodyPose{}, &src);
    std::vector<uint8_t> mask;
    ASSERT_TRUE(ContactRegion(m, "right_hand", &mask));
    ComposeOptions o;
    o.contact = "right_hand";
    o.size = 0.25;
    o.offset = Eigen::Vector3d(0, -0.15, 0);
    HeldObject box(MakeBox(8), "box", rig, src, center, human.means, skinner.anchor_vertex(), mask, o);

    body::BodyPose relaxed;
    relaxed.axis_angle = RelaxedPose();
    PenetrationStats plain, optimised;
    RigFrame frame;
    const int frames = 16;
    for (int t = 0; t <= frames; ++t) {
        rig.Pose(InterpolatePose(body::BodyPose{}, relaxed, Ease(std::min(1.0, t / 12.0))), &frame);
        const HeldObject::FrameResult r = box.Step(frame);
        plain.inside_fraction = std::max(plain.inside_fraction, r.plain_stats.inside_fraction);
        plain.max_depth = std::max(plain.max_depth, r.plain_stats.max_depth);
        optimised.inside_fraction = std::max(optimised.inside_fraction, r.optimised_stats.inside_fraction);
        optimised.max_depth = std::max(optimised.max_depth, r.optimised_stats.max_depth);
        optimised.contact_distance = std::max(optimised.contact_distance, r.optimised_stats.contact_distance);
        if (t == 0) {
            EXPECT_EQ(r.plain_stats.inside_fraction, 0);  // placed outside the hand
            EXPECT_LT((r.plain.rotation - Eigen::Matrix3d::Identity()).norm(), 1e-9);
            EXPECT_LT(r.plain.translation.norm(), 1e-9);
        }
    }
    std::printf(
        "held box, worst frame: plain inside %.1f%% depth %.1f mm; optimised inside %.2f%% depth %.1f mm, "
        "contact %.1f mm\n",
        100 * plain.inside_fraction, 1000 * plain.max_depth, 100 * optimised.inside_fraction,
        1000 * optimised.max_depth, 1000 * optimised.contact_distance);
    EXPECT_GT(plain.inside_fraction, 0.05);  // the plain average penetrates …
    EXPECT_GT(plain.max_depth, 0.03);
    // The optimised motion stays out: a few centres where the box touches the thigh sit less than the
    // margin inside (the optimisation sees a sample of the box, the measure every centre).
    EXPECT_LT(optimised.inside_fraction, 0.02);
    EXPECT_LT(optimised.max_depth, o.margin);     // at most the margin deep where it touches
    EXPECT_LT(optimised.contact_distance, 0.01);  // and within 1 cm of the hand
}

// --object-rotation / --object-offset are in the hand's rest frame: an object held by a PLY made in a
// raised-arm pose sits in the hand as it does for a PLY made at rest, carried by the hand's motion (world
// axes would not).
TEST(HeldObject, FlagsHoldTheObjectTheSameWayInAnyPose) {
    const body::BodyModel& m = DefaultModel();
    const BodyRig rig(m, {});
    std::vector<uint8_t> mask;
    ASSERT_TRUE(ContactRegion(m, "right_hand", &mask));
    const auto place = [&](const body::BodyPose& pose, bool world_frame) {
        const body::PosedBody posed = body::PoseBody(m, pose);
        const Eigen::Vector3d center = posed.vertices.colwise().mean().transpose();
        const io::GaussianCloud human = body::BodyToGaussians(
            m, posed.vertices.rowwise() - center.transpose(), body::BodyGaussianOptions{});
        const GaussianSkinner skinner(rig, human, pose, center, SkinningMode::kAuto, true, "human");
        RigFrame src;
        rig.Pose(pose, &src);
        ComposeOptions o;
        o.contact = "right_hand";
        o.size = 0.3;
        o.rotation_deg = Eigen::Vector3d(90, 0, 30);
        o.offset = Eigen::Vector3d(-0.05, 0, 0.1);
        o.world_frame = world_frame;
        const HeldObject obj(MakeBox(3), "box", rig, src, center, human.means, skinner.anchor_vertex(), mask,
                             o);
        Eigen::MatrixX3d world(obj.size(), 3);
        for (int64_t i = 0; i < obj.size(); ++i)
            for (int k = 0; k < 3; ++k) world(i, k) = obj.placed().means[3 * i + k] + center[k];
        return std::make_pair(world, src.joints[21]);  // 21: the right wrist
    };
    body::BodyPose raised;
    raised.axis_angle[3 * 17 + 2] = 1.1;   // right shoulder up
    raised.axis_angle[3 * 19 + 1] = 0.9;   // right elbow bent
    raised.axis_angle[3 * 21 + 0] = -0.5;  // right wrist turned
    const auto [at_rest, rest_wrist] = place(body::BodyPose{}, false);
    const auto [held, wrist] = place(raised, false);
    const auto [world_axes, unused] = place(raised, true);
    // Rest → raised for the hand: the wrist joint's transform (the rest pose's is the identity).
    ASSERT_LT((rest_wrist.leftCols<3>() - Eigen::Matrix3d::Identity()).norm(), 1e-9);
    const Eigen::Matrix3d R = wrist.leftCols<3>();
    const Eigen::MatrixX3d carried = (at_rest * R.transpose()).rowwise() + wrist.col(3).transpose();
    const double off = (held - carried).rowwise().norm().maxCoeff();
    const double off_world = (world_axes - carried).rowwise().norm().maxCoeff();
    std::printf(
        "object placed in a raised-arm PLY vs the rest placement carried by the wrist: %.1f mm "
        "(world axes: %.0f mm)\n",
        1000 * off, 1000 * off_world);
    EXPECT_LT(off, 0.012);       // LBS blends the hand's vertices: not exactly the wrist's rigid motion
    EXPECT_GT(off_world, 0.08);  // the old world-axis placement turns the box away from the hand
}

}  // namespace
}  // namespace gh::anim
