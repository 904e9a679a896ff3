#include "anim/clip.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "io/error.h"
#include "io/npz.h"
#include "scratch.h"

namespace gh::anim {
namespace {

std::string TempPath(const std::string& name) { return (gh::test::ScratchDir("anim_clip") / name).string(); }

TEST(InterpolatePose, SlerpsEachJointAndLerpsTrans) {
    body::BodyPose a, b;
    b.axis_angle[3 * 18 + 1] = 1.2;  // left elbow about Y
    b.axis_angle[0] = 0.4;
    b.trans = Eigen::Vector3d(1, 2, 3);
    const body::BodyPose mid = InterpolatePose(a, b, 0.5);
    EXPECT_NEAR(mid.axis_angle[3 * 18 + 1], 0.6, 1e-12);
    EXPECT_NEAR(mid.axis_angle[0], 0.2, 1e-12);
    EXPECT_NEAR((mid.trans - Eigen::Vector3d(0.5, 1, 1.5)).norm(), 0, 1e-12);
    // The shorter arc: 170° and −170° about X meet at 180°, not at 0°.
    body::BodyPose c, d;
    c.axis_angle[3] = 170.0 * M_PI / 180;
    d.axis_angle[3] = -170.0 * M_PI / 180;
    const body::BodyPose e = InterpolatePose(c, d, 0.5);
    EXPECT_NEAR(std::abs(e.axis_angle[3]), M_PI, 1e-9);
    EXPECT_DOUBLE_EQ(Ease(0), 0);
    EXPECT_DOUBLE_EQ(Ease(1), 1);
    EXPECT_DOUBLE_EQ(Ease(0.5), 0.5);
}

TEST(LoadAmassClip, ResamplesToTheOutputRate) {
    const int T = 121;  // 2 s at 60 fps
    std::vector<float> poses(T * 156, 0.f), trans(T * 3, 0.f);
    for (int t = 0; t < T; ++t) {
        poses[t * 156 + 3 * 4] = 0.01f * t;  // left knee, linear in time
        trans[t * 3 + 0] = 0.5f + 0.01f * t;
    }
    io::Npz npz;
    npz.Set("poses", io::Array::From<float>({T, 156}, poses));
    npz.Set("trans", io::Array::From<float>({T, 3}, trans));
    npz.Set("betas", io::Array::From<float>({16}, std::vector<float>(16, 0.f)));
    npz.Set("mocap_framerate", io::Array::From<double>({}, {60.0}));
    const std::string path = TempPath("amass.npz");
    io::WriteNpz(path, npz);
    const Clip clip = LoadAmassClip(path, 25, 0);
    EXPECT_EQ(clip.poses.size(), 51u);  // 0 … 2 s every 0.04 s
    // Frame k is at source frame 2.4·k: the knee angle 0.024·k; trans relative to the first frame.
    for (size_t k = 0; k < clip.poses.size(); ++k) {
        EXPECT_NEAR(clip.poses[k].axis_angle[12], 0.024 * k, 1e-5) << k;
        EXPECT_NEAR(clip.poses[k].trans.x(), 0.024 * k, 1e-5) << k;
    }
    EXPECT_EQ(LoadAmassClip(path, 25, 10).poses.size(), 10u);
    std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

TEST(LoadAmassClip, RejectsNoFrames) {
    io::Npz npz;
    npz.Set("poses", io::Array::From<float>({0, 72}, {}));
    npz.Set("mocap_framerate", io::Array::From<double>({}, {30.0}));
    const std::string path = TempPath("empty.npz");
    io::WriteNpz(path, npz);
    try {
        LoadAmassClip(path, 30, 0);
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(e.field(), "key 'poses'");
    }
    std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

TEST(LoadPoseClip, OnePoseGoesInAndBackOut) {
    std::vector<float> p(72, 0.f);
    p[3 * 18 + 1] = -1.0f;
    io::Npz npz;
    npz.Set("poses", io::Array::From<float>({1, 72}, p));
    const std::string path = TempPath("pose.npz");
    io::WriteNpz(path, npz);
    std::array<double, body::kSmplPoseDim> relaxed{};
    relaxed[3 * 16 + 2] = 1.2;
    const Clip clip = LoadPoseClip(path, 10, 1.0, relaxed, 0);
    ASSERT_EQ(clip.poses.size(), 26u);  // 1 s in, 0.5 s hold, 1 s out, at 10 fps
    EXPECT_NEAR(clip.poses.front().axis_angle[3 * 16 + 2], 1.2, 1e-9);
    EXPECT_NEAR(clip.poses.back().axis_angle[3 * 16 + 2], 1.2, 1e-9);
    EXPECT_NEAR(clip.poses[10].axis_angle[3 * 18 + 1], -1.0, 1e-6);
    EXPECT_NEAR(clip.poses[15].axis_angle[3 * 18 + 1], -1.0, 1e-6);
    EXPECT_NEAR(clip.poses[10].axis_angle[3 * 16 + 2], 0.0, 1e-6);
    std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

TEST(LoadPoseClip, IndexPicksOneSampleOfABatch) {
    std::vector<float> p(3 * 72, 0.f);
    for (int i = 0; i < 3; ++i) p[72 * i + 3 * 18 + 1] = -0.5f * static_cast<float>(i + 1);
    io::Npz npz;
    npz.Set("poses", io::Array::From<float>({3, 72}, p));
    const std::string path = TempPath("batch.npz");
    io::WriteNpz(path, npz);
    const std::array<double, body::kSmplPoseDim> relaxed{};
    EXPECT_EQ(LoadPoseClip(path, 10, 1.0, relaxed, 0).poses.size(), 21u);  // keyframes 0 → 1 → 2
    const Clip one = LoadPoseClip(path, 10, 1.0, relaxed, 0, 2);
    ASSERT_EQ(one.poses.size(), 26u);  // in, hold, out: as a file with that pose alone
    EXPECT_NEAR(one.poses[12].axis_angle[3 * 18 + 1], -1.5, 1e-6);
    try {
        LoadPoseClip(path, 10, 1.0, relaxed, 0, 3);
        FAIL() << "no error";
    } catch (const InputError& e) {
        EXPECT_EQ(e.field(), "key 'poses'");
        EXPECT_NE(std::string(e.what()).find("--index 3"), std::string::npos);
    }
    std::filesystem::remove_all(std::filesystem::path(path).parent_path());
}

TEST(RelaxedPose, LowersTheArms) {
    const auto p = RelaxedPose();
    // Shoulders (16 left, 17 right) rotated about Z by opposite, large angles; legs straight.
    EXPECT_LT(p[3 * 16 + 2], -0.8);
    EXPECT_GT(p[3 * 17 + 2], 0.8);
    EXPECT_NEAR(p[3 * 4], 0, 0.2);
}

}  // namespace
}  // namespace gh::anim
