// Caption preprocessing, keyframe selection and the AMASS reader on a fixture written here (the dataset
// layouts end to end are in tests/cli/motiongen_cli_test.py).
#include "motion/readers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "io/error.h"
#include "io/npz.h"

namespace gh::motion {
namespace {

TEST(Preprocess, RemovesTemporalMarkersAndUnifiesTheSubject) {
    EXPECT_EQ(PreprocessCaption("A man walks forward, then turns around."),
              "a person walks forward, turns around");
    EXPECT_EQ(PreprocessCaption("first the person raises the left arm and then waves"),
              "a person raises the left arm and waves");
    EXPECT_EQ(PreprocessCaption("Someone starts to jump. After that he sits down"),
              "a person jumps. the person sits down");
    EXPECT_EQ(PreprocessCaption("she finally puts her hands on her hips"),
              "a person puts the hands on the hips");
    EXPECT_EQ(PreprocessCaption("kicks with the right leg"), "kicks with the right leg");
}

TEST(Keyframes, PeaksAreTheExtremesOfTheCycleAndIntervalsAreRegular) {
    // Joint 1 swings in triangles peaking at frames 10 (+3), 30 (−5), 50 (+4), 70 (−2); the mean is zero, so
    // the displacement peaks there, largest first: 30, 50, 10 (returned in frame order).
    std::vector<std::array<float, 72>> poses(80);
    const float peak[4] = {3, -5, 4, -2};
    for (int f = 0; f < 80; ++f) {
        poses[f].fill(0.f);
        poses[f][3] = peak[f / 20] * (1.f - std::abs(f % 20 - 10) / 10.f);
    }
    KeyframeOptions o;
    o.max = 3;
    EXPECT_EQ(SelectKeyframes(poses, 0, 80, 20, o), (std::vector<int>{10, 30, 50}));
    o.mode = "interval";
    o.interval_s = 0.5;
    EXPECT_EQ(SelectKeyframes(poses, 5, 80, 20, o), (std::vector<int>{5, 15, 25}));
    o.mode = "both";
    o.max = 2;
    EXPECT_EQ(SelectKeyframes(poses, 0, 80, 20, o), (std::vector<int>{0, 10, 30, 50}));
    EXPECT_TRUE(SelectKeyframes(poses, 60, 50, 20, o).empty());
}

TEST(Amass, SmplHToSmplInTheYUpWorld) {
    const std::string path = ::testing::TempDir() + "/motion_amass_fixture.npz";
    std::vector<double> poses(2 * 156, 0.0), trans = {1, 2, 3, 4, 5, 6};
    for (int k = 0; k < 156; ++k) poses[156 + k] = 0.001 * k;
    poses[0] = M_PI / 2;  // frame 0 upright in the Z-up world
    io::Npz npz;
    npz.Set("poses", io::Array::From<double>({2, 156}, poses));
    npz.Set("trans", io::Array::From<double>({2, 3}, trans));
    npz.Set("betas", io::Array::From<double>({16}, std::vector<double>(16, 0.5)));
    npz.Set("mocap_framerate", io::Array::From<double>({}, {120.0}));
    io::WriteNpz(path, npz);
    const AmassSequence s = ReadAmass(path);
    ASSERT_EQ(s.frames(), 2);
    EXPECT_EQ(s.fps, 120);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(s.poses[0][k], 0, 1e-7);
    for (int k = 3; k < 66; ++k) EXPECT_FLOAT_EQ(s.poses[1][k], static_cast<float>(0.001 * k));
    for (int k = 66; k < 72; ++k) EXPECT_EQ(s.poses[1][k], 0.f);  // SMPL hand joints zero
    EXPECT_FLOAT_EQ(s.trans[0].x(), 1);
    EXPECT_FLOAT_EQ(s.trans[0].y(), 3);  // Z up → Y up
    EXPECT_FLOAT_EQ(s.trans[0].z(), -2);
    EXPECT_FLOAT_EQ(s.betas[9], 0.5f);
    io::Npz bad;
    bad.Set("poses", io::Array::From<double>({2, 69}, std::vector<double>(138, 0.0)));
    bad.Set("mocap_framerate", io::Array::From<double>({}, {60.0}));
    io::WriteNpz(path, bad);
    try {
        ReadAmass(path);
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), path);
        EXPECT_EQ(e.field(), "key 'poses'");
    }
    std::remove(path.c_str());
}

}  // namespace
}  // namespace gh::motion
