// Camera sampling statistics (seed 001's 0.25 split and ranges), the fixed ring, and prompt construction.
#include "refine/cameras.h"

#include <gtest/gtest.h>

#include <cmath>

#include "io/error.h"
#include "refine/prompts.h"

namespace gh::refine {
namespace {

// A stick figure in parts: head at y 1.6, arms at x ±0.6, torso at the origin column, legs below.
io::GaussianCloud StickFigure() {
    io::GaussianCloud c;
    const struct {
        int part;
        double x, y;
    } pts[] = {{0, 0, 1.5}, {0, 0.2, 1.8}, {1, 0.6, 1.3}, {1, 0.8, 1.2}, {2, -0.6, 1.3}, {2, -0.8, 1.2},
               {3, 0, 1.1}, {3, 0, 0.9},   {4, 0.1, 0.5}, {4, 0.1, 0.1}, {5, -0.1, 0.5}, {5, -0.1, 0.1}};
    c.Resize(std::size(pts), 0);
    for (size_t i = 0; i < std::size(pts); ++i) {
        c.means[3 * i] = static_cast<float>(pts[i].x);
        c.means[3 * i + 1] = static_cast<float>(pts[i].y);
        c.binding.part.push_back(static_cast<uint8_t>(pts[i].part));
    }
    return c;
}

// Where a world point lands in the image.
Eigen::Vector2d Project(const splat::Camera& cam, const Eigen::Vector3d& p) {
    const Eigen::Vector3d q = cam.rotation() * p + cam.translation();
    return {cam.fx * q.x() / q.z() + cam.cx, cam.fy * q.y() / q.z() + cam.cy};
}

TEST(FocusRegions, FromPartLabels) {
    const FocusRegions r = ComputeFocusRegions(StickFigure());
    ASSERT_TRUE(r.has_parts);
    EXPECT_NEAR(r.centre[int(Focus::kHead)].y(), 1.65, 1e-6);
    EXPECT_NEAR(r.centre[int(Focus::kArms)].x(), 0.0, 1e-6);
    EXPECT_NEAR(r.centre[int(Focus::kLegs)].y(), 0.3, 1e-6);
    EXPECT_NEAR(r.centre[int(Focus::kBody)].y(), 0.95, 1e-6);
    io::GaussianCloud unlabelled = StickFigure();
    unlabelled.binding.part.clear();
    const FocusRegions u = ComputeFocusRegions(unlabelled);
    EXPECT_FALSE(u.has_parts);
    EXPECT_EQ(u.centre[int(Focus::kHead)], u.centre[int(Focus::kBody)]);
}

TEST(CameraSampler, HybridSplitsAQuarterEachWithinTheRanges) {
    CameraOptions o;  // hybrid, seed 001's ranges
    o.size = 64;
    const FocusRegions regions = ComputeFocusRegions(StickFigure());
    CameraSampler sampler(o, regions);
    std::mt19937_64 rng(1);
    const int n = 40000;
    int counts[4] = {};
    double az_sum = 0;
    for (int it = 0; it < n / 4; ++it) {
        for (const View& v : sampler.Sample(it, 4, rng)) {
            ++counts[int(v.focus)];
            az_sum += v.azimuth_deg;
            ASSERT_GE(v.azimuth_deg, -180);
            ASSERT_LE(v.azimuth_deg, 180);
            ASSERT_GE(v.elevation_deg, -30);
            ASSERT_LE(v.elevation_deg, 30);
            ASSERT_GE(v.distance, 1.5);
            ASSERT_LE(v.distance, 2.0);
            ASSERT_LE(v.fov_y_deg, 70);
            if (v.focus == Focus::kBody) {
                ASSERT_GE(v.fov_y_deg, 40);
            }
            // The camera sits at `distance` from its region's centre and looks straight at it.
            const Eigen::Vector3d& c = regions.centre[int(v.focus)];
            ASSERT_NEAR((v.camera.center() - c).norm(), v.distance, 1e-9);
            const Eigen::Vector2d px = Project(v.camera, c);
            ASSERT_NEAR(px.x(), 32, 1e-6);
            ASSERT_NEAR(px.y(), 32, 1e-6);
        }
    }
    // Binomial(40000, 0.25): σ = 86.6; 5σ bounds.
    for (int f = 0; f < 4; ++f) EXPECT_NEAR(counts[f], n / 4, 5 * 86.6) << FocusName(Focus(f));
    EXPECT_NEAR(az_sum / n, 0.0, 5 * 104 / std::sqrt(n));  // uniform on [−180, 180]: σ = 103.9
}

TEST(CameraSampler, LocalCamerasZoomOntoTheirRegion) {
    CameraOptions o;
    o.size = 100;
    o.focus_probability = {0, 1, 0, 0};  // head only
    const FocusRegions regions = ComputeFocusRegions(StickFigure());
    CameraSampler sampler(o, regions);
    std::mt19937_64 rng(3);
    for (const View& v : sampler.Sample(0, 50, rng)) {
        ASSERT_EQ(v.focus, Focus::kHead);
        // The region's bounding sphere spans focal_fill of the image height (up to the FOV clamp).
        const double half = std::tan(v.fov_y_deg * M_PI / 360) * v.distance;
        EXPECT_NEAR(regions.radius[int(Focus::kHead)] / half, o.focal_fill, 1e-9);
    }
}

TEST(CameraSampler, FixedRingSeesEveryCameraEquallyAndIsSeedFree) {
    CameraOptions o;
    o.mode = CameraMode::kFixed;
    o.size = 32;
    CameraSampler sampler(o, ComputeFocusRegions(StickFigure()));
    std::mt19937_64 rng(0);
    int seen[8] = {};
    for (int it = 0; it < 6; ++it) {
        for (const View& v : sampler.Sample(it, 4, rng)) {
            EXPECT_NEAR(v.distance, 3.0, 0);
            const int k = static_cast<int>(std::lround(v.azimuth_deg / 45.0));
            ASSERT_GE(k, 0);
            ASSERT_LT(k, 8);
            ++seen[k];
            EXPECT_EQ(v.elevation_deg, k % 2 == 0 ? 15.0 : -15.0);
        }
    }
    for (int k = 0; k < 8; ++k) EXPECT_EQ(seen[k], 3);
}

TEST(CameraSampler, SameSeedSameViews) {
    CameraSampler sampler(CameraOptions{}, ComputeFocusRegions(StickFigure()));
    std::mt19937_64 a(42), b(42);
    const auto va = sampler.Sample(0, 8, a), vb = sampler.Sample(0, 8, b);
    for (int i = 0; i < 8; ++i) EXPECT_EQ(va[i].camera.world_to_camera, vb[i].camera.world_to_camera);
}

TEST(CameraOptions, RejectsBadRanges) {
    CameraOptions o;
    o.distance_min = 3;  // above max
    EXPECT_THROW(o.Check(), UsageError);
    o = CameraOptions{};
    o.focus_probability = {0.5, 0.5, 0.5, 0};
    EXPECT_THROW(o.Check(), UsageError);
    o = CameraOptions{};
    o.fov_max = 190;
    EXPECT_THROW(o.Check(), UsageError);
    EXPECT_THROW(ParseCameraMode("orbit"), UsageError);
}

TEST(Prompts, ViewThresholds) {
    EXPECT_EQ(ClassifyView(0, 0), ViewDirection::kFront);
    EXPECT_EQ(ClassifyView(44.9, 0), ViewDirection::kFront);
    EXPECT_EQ(ClassifyView(-44.9, 0), ViewDirection::kFront);
    EXPECT_EQ(ClassifyView(45, 0), ViewDirection::kSide);
    EXPECT_EQ(ClassifyView(135, 0), ViewDirection::kSide);
    EXPECT_EQ(ClassifyView(135.1, 0), ViewDirection::kBack);
    EXPECT_EQ(ClassifyView(-170, 0), ViewDirection::kBack);
    EXPECT_EQ(ClassifyView(350, 0), ViewDirection::kFront);  // wraps
    EXPECT_EQ(ClassifyView(200, 0), ViewDirection::kBack);
    EXPECT_EQ(ClassifyView(0, 60), ViewDirection::kFront);
    EXPECT_EQ(ClassifyView(0, 60.5), ViewDirection::kOverhead);
}

TEST(Prompts, FocalPrefixesFollowTheCamera) {
    PromptOptions o;
    o.subject = "a man in a red coat";
    View v;
    v.azimuth_deg = 90;
    EXPECT_EQ(ViewPrompt(o, v), "a man in a red coat, side view");
    v.focus = Focus::kHead;
    EXPECT_EQ(ViewPrompt(o, v), "Face ++ of a man in a red coat, side view");
    v.focus = Focus::kArms;
    v.azimuth_deg = 10;
    EXPECT_EQ(ViewPrompt(o, v), "Arm ++ of a man in a red coat, front view");
    v.focus = Focus::kLegs;
    v.azimuth_deg = 180;
    EXPECT_EQ(ViewPrompt(o, v), "Two legs ++ of a man in a red coat, back view");
    o.focal_prefix = false;
    o.view_suffix = false;
    EXPECT_EQ(ViewPrompt(o, v), "a man in a red coat");
}

}  // namespace
}  // namespace gh::refine
