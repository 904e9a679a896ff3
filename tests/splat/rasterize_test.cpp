// Forward rasteriser: analytic cases, culling and robustness, the dense double reference, determinism.
#include "splat/rasterize.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <memory>

#include "io/error.h"
#include "reference_renderer.h"

namespace gh::splat {
namespace {

using testing::FloatScene;
using testing::Scene;

constexpr double kC0 = 0.28209479177387814;

// fx = fy = f, principal point (cx, cy), identity pose: the camera looks along world +z.
Camera AxisCamera(int width, int height, double f, double cx, double cy) {
    Camera cam;
    cam.width = width;
    cam.height = height;
    cam.fx = cam.fy = f;
    cam.cx = cx;
    cam.cy = cy;
    return cam;
}

// Appends an isotropic Gaussian (scale sigma, opacity o, DC colour rgb) at `mean`, SH degree 0.
void AddGaussian(FloatScene* s, Eigen::Vector3d mean, double sigma, double o, Eigen::Vector3d rgb) {
    for (int k = 0; k < 3; ++k) s->means.push_back(static_cast<float>(mean[k]));
    for (int k = 0; k < 3; ++k) s->log_scales.push_back(static_cast<float>(std::log(sigma)));
    s->quats.insert(s->quats.end(), {1.f, 0.f, 0.f, 0.f});
    s->opacities.push_back(static_cast<float>(std::log(o / (1 - o))));
    for (int k = 0; k < 3; ++k) s->sh.push_back(static_cast<float>((rgb[k] - 0.5) / kC0));
}

size_t Pixel(const RenderOutput& out, int x, int y) { return static_cast<size_t>(y) * out.width + x; }

TEST(RasterizeTest, SingleIsotropicPeakProfileAndIntegral) {
    // σ_px² = (f σ / z)² + 0.3 = (200·0.05/4)² + 0.3 = 6.55; the mean sits on the centre of pixel (32, 32).
    const Camera cam = AxisCamera(64, 64, 200, 32.5, 32.5);
    const double o = 0.3, sigma2 = std::pow(200 * 0.05 / 4, 2) + 0.3;
    FloatScene s;
    AddGaussian(&s, {0, 0, 4}, 0.05, o, {1, 1, 1});
    RenderOptions opt;
    const RenderOutput out = Render(s.view(), cam, opt);
    EXPECT_EQ(out.num_visible, 1);
    EXPECT_NEAR(out.alpha[Pixel(out, 32, 32)], o, 1e-6);
    EXPECT_NEAR(out.rgb[Pixel(out, 32, 32) * 3], o, 1e-6);
    for (int d = 1; d <= 6; ++d) {
        EXPECT_NEAR(out.alpha[Pixel(out, 32 + d, 32)], o * std::exp(-d * d / (2 * sigma2)), 1e-6) << d;
        EXPECT_NEAR(out.alpha[Pixel(out, 32, 32 - d)], o * std::exp(-d * d / (2 * sigma2)), 1e-6) << d;
    }
    double integral = 0;
    for (float a : out.alpha) integral += a;
    // Untruncated: o·2πσ². The 1/255 cutoff keeps the disc where o·exp(−r²/2σ²) ≥ 1/255 (inside the 3σ box
    // here), whose mass is 2πσ²(o − 1/255).
    EXPECT_NEAR(integral, 2 * M_PI * sigma2 * (o - 1.0 / 255), 0.003 * integral);
    EXPECT_NEAR(integral, 2 * M_PI * sigma2 * o, 0.02 * integral);
    EXPECT_NEAR(out.depth[Pixel(out, 32, 32)], o * 4, 1e-5);
    EXPECT_NEAR(out.depth_expected[Pixel(out, 32, 32)], 4, 1e-5);
    EXPECT_NEAR(out.depth_expected[Pixel(out, 35, 30)], 4, 1e-5);
    EXPECT_EQ(out.depth_expected[Pixel(out, 0, 0)], 0.f);  // nothing there
}

TEST(RasterizeTest, HalfPixelConventionIsSymmetric) {
    FloatScene s;
    AddGaussian(&s, {0, 0, 3}, 0.04, 0.5, {0.2, 0.6, 0.9});
    // Mean on a pixel centre: the image is mirror-symmetric about that pixel.
    {
        const RenderOutput out = Render(s.view(), AxisCamera(40, 30, 150, 20.5, 15.5), {});
        for (int d = 1; d < 10; ++d) {
            EXPECT_EQ(out.alpha[Pixel(out, 20 + d, 15)], out.alpha[Pixel(out, 20 - d, 15)]) << d;
            EXPECT_EQ(out.alpha[Pixel(out, 20, 15 + d)], out.alpha[Pixel(out, 20, 15 - d)]) << d;
            EXPECT_LT(out.alpha[Pixel(out, 20 + d, 15)], out.alpha[Pixel(out, 20, 15)]);
        }
    }
    // Principal point on a pixel corner (cx = W/2): symmetric about the boundary between pixels 19 and 20.
    {
        const RenderOutput out = Render(s.view(), AxisCamera(40, 30, 150, 20, 15), {});
        for (int d = 0; d < 10; ++d) {
            EXPECT_EQ(out.alpha[Pixel(out, 20 + d, 15)], out.alpha[Pixel(out, 19 - d, 15)]) << d;
            EXPECT_EQ(out.alpha[Pixel(out, 20, 15 + d)], out.alpha[Pixel(out, 20, 14 - d)]) << d;
        }
    }
}

TEST(RasterizeTest, TwoGaussiansCompositeFrontToBack) {
    const Camera cam = AxisCamera(33, 33, 100, 16.5, 16.5);
    const double o1 = 0.6, o2 = 0.7, z1 = 2, z2 = 3;
    const Eigen::Vector3d c1(1, 0, 0), c2(0, 1, 0), bg(0.1, 0.2, 0.3);
    RenderOptions opt;
    opt.background = bg.cast<float>();
    for (int swap = 0; swap < 2; ++swap) {
        FloatScene s;  // listing order must not matter: the depth sort decides
        if (swap == 0) {
            AddGaussian(&s, {0, 0, z1}, 0.05, o1, c1);
            AddGaussian(&s, {0, 0, z2}, 0.05, o2, c2);
        } else {
            AddGaussian(&s, {0, 0, z2}, 0.05, o2, c2);
            AddGaussian(&s, {0, 0, z1}, 0.05, o1, c1);
        }
        const RenderOutput out = Render(s.view(), cam, opt);
        const size_t p = Pixel(out, 16, 16);
        const double t_final = (1 - o1) * (1 - o2);
        const Eigen::Vector3d expect = o1 * c1 + (1 - o1) * o2 * c2 + t_final * bg;
        for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.rgb[p * 3 + c], expect[c], 1e-6) << swap;
        EXPECT_NEAR(out.alpha[p], 1 - t_final, 1e-6);
        const double d = o1 * z1 + (1 - o1) * o2 * z2;
        EXPECT_NEAR(out.depth[p], d, 1e-5);
        EXPECT_NEAR(out.depth_expected[p], d / (1 - t_final), 1e-5);
        // Far from both: background only.
        const size_t corner = Pixel(out, 0, 32);
        for (int c = 0; c < 3; ++c) EXPECT_FLOAT_EQ(out.rgb[corner * 3 + c], static_cast<float>(bg[c]));
        EXPECT_EQ(out.alpha[corner], 0.f);
    }
}

TEST(RasterizeTest, EarlyStopExcludesTheGaussianThatCrossesTheThreshold) {
    // Five stacked Gaussians of α = 0.95: T = 0.05, 0.0025, 1.25e-4, then 6.25e-6 < 1e-4 stops (4th
    // excluded).
    const Camera cam = AxisCamera(17, 17, 100, 8.5, 8.5);
    FloatScene s;
    const Eigen::Vector3d colors[5] = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}, {1, 1, 0}, {0, 1, 1}};
    for (int i = 0; i < 5; ++i) AddGaussian(&s, {0, 0, 2.0 + i}, 0.1, 0.95, colors[i]);
    const RenderOutput out = Render(s.view(), cam, {});
    const size_t p = Pixel(out, 8, 8);
    Eigen::Vector3d expect = Eigen::Vector3d::Zero();
    double t = 1;
    for (int i = 0; i < 3; ++i) {
        expect += 0.95 * t * colors[i];
        t *= 0.05;
    }
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(out.rgb[p * 3 + c], expect[c], 1e-5);
    EXPECT_NEAR(out.alpha[p], 1 - t, 1e-6);
}

TEST(RasterizeTest, AlphaIsClampedAt099) {
    const Camera cam = AxisCamera(17, 17, 100, 8.5, 8.5);
    FloatScene s;
    AddGaussian(&s, {0, 0, 2}, 0.1, 0.9999, {1, 1, 1});
    const RenderOutput out = Render(s.view(), cam, {});
    EXPECT_NEAR(out.alpha[Pixel(out, 8, 8)], 0.99, 1e-6);
}

TEST(RasterizeTest, AntialiasedCompensation) {
    const Camera cam = AxisCamera(64, 64, 200, 32.5, 32.5);
    FloatScene s;
    AddGaussian(&s, {0, 0, 4}, 0.01, 0.8, {1, 1, 1});  // σ_px = 0.5: ρ = 0.25 / 0.55
    RenderOptions opt;
    opt.antialiased = true;
    const RenderOutput out = Render(s.view(), cam, opt);
    const double s2 = std::pow(200 * 0.01 / 4, 2);
    EXPECT_NEAR(out.alpha[Pixel(out, 32, 32)], 0.8 * s2 / (s2 + 0.3), 1e-6);
    // A point-like Gaussian: ρ floors at 0.005; with o ≈ 1 it stays visible at α = 0.005, with o = 0.5 it
    // drops below 1/255 and is culled.
    FloatScene tiny;
    AddGaussian(&tiny, {0, 0, 4}, 1e-7, 0.99999, {1, 1, 1});
    const RenderOutput t1 = Render(tiny.view(), cam, opt);
    EXPECT_EQ(t1.num_visible, 1);
    EXPECT_NEAR(t1.alpha[Pixel(t1, 32, 32)], 0.005, 1e-6);
    tiny.opacities[0] = 0;
    EXPECT_EQ(Render(tiny.view(), cam, opt).num_visible, 0);
}

TEST(RasterizeTest, BackgroundOnlyWhenEmpty) {
    FloatScene s;
    RenderOptions opt;
    opt.background = Eigen::Vector3f(0.25f, 0.5f, 1.f);
    RenderState state;
    const RenderOutput out = Render(s.view(), AxisCamera(21, 13, 20, 10.5, 6.5), opt, &state);
    ASSERT_EQ(out.rgb.size(), 21u * 13 * 3);
    for (size_t p = 0; p < out.alpha.size(); ++p) {
        EXPECT_EQ(out.rgb[p * 3 + 0], 0.25f);
        EXPECT_EQ(out.rgb[p * 3 + 2], 1.f);
        EXPECT_EQ(out.alpha[p], 0.f);
        EXPECT_EQ(out.depth[p], 0.f);
        EXPECT_EQ(out.depth_expected[p], 0.f);
    }
    RenderGradients g;
    g.rgb.assign(out.rgb.size(), 1.f);
    GaussianGradients grads;
    RenderBackward(s.view(), AxisCamera(21, 13, 20, 10.5, 6.5), opt, state, g, &grads);
    EXPECT_TRUE(grads.means.empty());
}

TEST(RasterizeTest, Culling) {
    const Camera cam = AxisCamera(32, 32, 50, 16, 16);
    FloatScene s;
    AddGaussian(&s, {0, 0, -2}, 0.1, 0.5, {1, 1, 1});   // behind
    AddGaussian(&s, {0, 0, 0.1}, 0.1, 0.5, {1, 1, 1});  // in front of the near plane 0.2
    AddGaussian(&s, {30, 0, 2}, 0.1, 0.5, {1, 1, 1});   // far off screen
    AddGaussian(&s, {0, 0, 2}, 0.1, 0.003, {1, 1, 1});  // opacity < 1/255
    const RenderOutput out = Render(s.view(), cam, {});
    EXPECT_EQ(out.num_visible, 0);
    EXPECT_EQ(out.num_skipped_invalid, 0);
    for (float a : out.alpha) EXPECT_EQ(a, 0.f);
    RenderOptions near_opt;
    near_opt.near_plane = 0.01f;  // gsplat's near plane lets the second one through
    EXPECT_EQ(Render(s.view(), cam, near_opt).num_visible, 1);
}

TEST(RasterizeTest, InvalidAndExtremeGaussiansAreSkippedWithoutNaN) {
    const Camera cam = testing::MakeCamera(48, 40, 1.2, 7);
    Scene base = testing::MakeSyntheticSplats(12, 1, 3, cam);
    FloatScene s = testing::ToFloat(base);
    const float nan = std::numeric_limits<float>::quiet_NaN(), inf = std::numeric_limits<float>::infinity();
    const int k = 4;
    s.means[0 * 3 + 1] = nan;
    s.log_scales[1 * 3 + 2] = inf;
    s.quats[2 * 4 + 0] = nan;
    s.quats[3 * 4 + 0] = s.quats[3 * 4 + 1] = s.quats[3 * 4 + 2] = s.quats[3 * 4 + 3] = 0;  // zero quaternion
    s.opacities[4] = -inf;
    s.sh[(5 * k + 2) * 3 + 1] = nan;
    s.log_scales[6 * 3 + 0] = 80.f;  // finite but exp → 5.5e34: the covariance overflows
    s.log_scales[7 * 3 + 0] = s.log_scales[7 * 3 + 1] = s.log_scales[7 * 3 + 2] = 50.f;  // 5e21: Σ overflows
    // Valid extremes: zero / tiny scales, a huge Gaussian straddling the camera, one behind it.
    s.log_scales[8 * 3 + 0] = s.log_scales[8 * 3 + 1] = s.log_scales[8 * 3 + 2] = -100.f;
    s.log_scales[9 * 3 + 0] = s.log_scales[9 * 3 + 1] = s.log_scales[9 * 3 + 2] = 3.f;  // 20 m
    s.means[10 * 3 + 2] = -s.means[10 * 3 + 2];
    RenderState state;
    RenderOptions opt;
    for (bool aa : {false, true}) {
        opt.antialiased = aa;
        const RenderOutput out = Render(s.view(), cam, opt, &state);
        EXPECT_EQ(out.num_skipped_invalid, 8);
        EXPECT_GE(out.num_visible, 2);
        for (float v : out.rgb) ASSERT_TRUE(std::isfinite(v));
        for (float v : out.alpha) ASSERT_TRUE(std::isfinite(v));
        for (float v : out.depth) ASSERT_TRUE(std::isfinite(v));
        for (float v : out.depth_expected) ASSERT_TRUE(std::isfinite(v));
        RenderGradients g;
        g.rgb.assign(out.rgb.size(), 0.5f);
        g.alpha.assign(out.alpha.size(), -0.25f);
        g.depth.assign(out.alpha.size(), 0.1f);
        g.depth_expected.assign(out.alpha.size(), 0.2f);
        GaussianGradients grads;
        RenderBackward(s.view(), cam, opt, state, g, &grads);
        ASSERT_EQ(grads.means.size(), 36u);
        for (const auto* v : {&grads.means, &grads.log_scales, &grads.quats, &grads.opacities, &grads.sh}) {
            for (float x : *v) ASSERT_TRUE(std::isfinite(x));
        }
        for (int i = 0; i < 8; ++i) EXPECT_EQ(grads.opacities[i], 0.f) << i;
    }
}

struct ReferenceCase {
    int width, height, degree, count;
    bool antialiased;
    uint64_t seed;
};

class MatchesReference : public ::testing::TestWithParam<ReferenceCase> {};

TEST_P(MatchesReference, TiledFloatMatchesDenseDouble) {
    const ReferenceCase rc = GetParam();
    const Camera cam = testing::MakeCamera(rc.width, rc.height, 1.1, rc.seed);
    testing::SceneParams params;
    params.max_opacity = 0.97;
    const Scene scene = testing::MakeSyntheticSplats(rc.count, rc.degree, rc.seed * 7 + 1, cam, params);
    RenderOptions opt;
    opt.antialiased = rc.antialiased;
    opt.background = Eigen::Vector3f(0.3f, 0.1f, 0.7f);
    const testing::ReferenceImages ref = testing::RenderReference(scene, cam, opt);
    const FloatScene fs = testing::ToFloat(scene);
    // Compare against the reference of the float-rounded scene, so only the arithmetic differs.
    Scene rounded;
    rounded.sh_degree = scene.sh_degree;
    rounded.means.assign(fs.means.begin(), fs.means.end());
    rounded.log_scales.assign(fs.log_scales.begin(), fs.log_scales.end());
    rounded.quats.assign(fs.quats.begin(), fs.quats.end());
    rounded.opacities.assign(fs.opacities.begin(), fs.opacities.end());
    rounded.sh.assign(fs.sh.begin(), fs.sh.end());
    const testing::ReferenceImages r = testing::RenderReference(rounded, cam, opt);
    const RenderOutput out = Render(fs.view(), cam, opt);
    ASSERT_EQ(out.rgb.size(), r.rgb.size());
    double covered = 0;
    for (double a : r.alpha) covered += a > 0.05;
    EXPECT_GT(covered, 0.3 * r.alpha.size());  // the scene is not trivially empty
    auto expect_close = [](const std::vector<float>& got, const std::vector<double>& want, const char* what) {
        int bad = 0;
        for (size_t i = 0; i < got.size(); ++i) {
            const double tol = 1e-5 * std::max(1.0, std::abs(want[i]));
            if (!(std::abs(got[i] - want[i]) <= tol) && bad++ < 5) {
                ADD_FAILURE() << what << "[" << i << "] = " << got[i] << ", reference " << want[i];
            }
        }
        EXPECT_EQ(bad, 0) << what;
    };
    expect_close(out.rgb, r.rgb, "rgb");
    expect_close(out.alpha, r.alpha, "alpha");
    expect_close(out.depth, r.depth, "depth");
    expect_close(out.depth_expected, r.depth_expected, "depth_expected");
    (void)ref;
}

INSTANTIATE_TEST_SUITE_P(
    RandomScenes, MatchesReference,
    ::testing::Values(ReferenceCase{37, 29, 0, 40, false, 1}, ReferenceCase{77, 45, 1, 80, false, 2},
                      ReferenceCase{50, 61, 2, 60, true, 3}, ReferenceCase{64, 48, 3, 90, false, 4},
                      ReferenceCase{33, 17, 3, 30, true, 5}, ReferenceCase{100, 70, 2, 150, false, 6}));

TEST(RasterizeTest, ShDegreeOptionLimitsEvaluation) {
    const Camera cam = testing::MakeCamera(40, 30, 1.1, 9);
    const Scene scene = testing::MakeSyntheticSplats(30, 3, 11, cam);
    RenderOptions opt;
    opt.sh_degree = 1;
    const testing::ReferenceImages r = testing::RenderReference(scene, cam, opt);
    const RenderOutput out = Render(testing::ToFloat(scene).view(), cam, opt);
    for (size_t i = 0; i < out.rgb.size(); ++i) ASSERT_NEAR(out.rgb[i], r.rgb[i], 2e-5) << i;
}

bool SameBits(const std::vector<float>& a, const std::vector<float>& b) {
    return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

TEST(RasterizeTest, DeterministicForAnyThreadCount) {
    const Camera cam = testing::MakeCamera(150, 110, 1.0, 21);
    const FloatScene s = testing::ToFloat(testing::MakeSyntheticSplats(400, 2, 5, cam));
    RenderOptions opt;
    opt.background = Eigen::Vector3f(0.2f, 0.2f, 0.2f);
    auto run = [&](RenderOutput* out, GaussianGradients* grads) {
        RenderState state;
        *out = Render(s.view(), cam, opt, &state);
        RenderGradients g;
        g.rgb.assign(out->rgb.size(), 0.f);
        for (size_t i = 0; i < g.rgb.size(); ++i) g.rgb[i] = std::sin(0.37f * i);
        g.depth_expected.assign(out->alpha.size(), 0.3f);
        RenderBackward(s.view(), cam, opt, state, g, grads);
    };
    RenderOutput first, out;
    GaussianGradients first_grads, grads;
    run(&first, &first_grads);
    for (int threads : {0, 1, 2, 0}) {
        std::unique_ptr<tbb::global_control> limit;
        if (threads > 0) {
            limit =
                std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
        }
        for (int rep = 0; rep < 2; ++rep) {
            grads = {};
            run(&out, &grads);
            EXPECT_TRUE(SameBits(out.rgb, first.rgb)) << threads;
            EXPECT_TRUE(SameBits(out.depth_expected, first.depth_expected)) << threads;
            EXPECT_TRUE(SameBits(grads.means, first_grads.means)) << threads;
            EXPECT_TRUE(SameBits(grads.quats, first_grads.quats)) << threads;
            EXPECT_TRUE(SameBits(grads.sh, first_grads.sh)) << threads;
        }
    }
}

// A reused RenderOutput (the buffers of a previous, larger frame) gives the same bits as a fresh one, and
// depth_outputs = false leaves the depth images empty without changing rgb/alpha.
TEST(RasterizeTest, ReusedOutputAndOptionalDepth) {
    const Camera big = testing::MakeCamera(90, 70, 1.0, 31), cam = testing::MakeCamera(61, 43, 1.0, 32);
    const FloatScene s = testing::ToFloat(testing::MakeSyntheticSplats(200, 1, 8, cam));
    RenderOptions opt;
    const RenderOutput fresh = Render(s.view(), cam, opt);
    RenderOutput reused;
    Render(s.view(), big, opt, nullptr, &reused);
    Render(s.view(), cam, opt, nullptr, &reused);
    EXPECT_EQ(reused.width, 61);
    EXPECT_TRUE(SameBits(reused.rgb, fresh.rgb));
    EXPECT_TRUE(SameBits(reused.alpha, fresh.alpha));
    EXPECT_TRUE(SameBits(reused.depth, fresh.depth));
    EXPECT_TRUE(SameBits(reused.depth_expected, fresh.depth_expected));
    // The output's scratch (sort, tile lists) from a larger scene does not leak into a smaller one.
    const FloatScene small = testing::ToFloat(testing::MakeSyntheticSplats(37, 2, 13, cam));
    const RenderOutput small_fresh = Render(small.view(), cam, opt);
    Render(small.view(), cam, opt, nullptr, &reused);
    EXPECT_TRUE(SameBits(reused.rgb, small_fresh.rgb));
    EXPECT_EQ(reused.num_visible, small_fresh.num_visible);
    RenderOutput copy = reused;  // copies start with empty scratch and render the same
    Render(s.view(), cam, opt, nullptr, &copy);
    EXPECT_TRUE(SameBits(copy.rgb, fresh.rgb));
    opt.depth_outputs = false;
    Render(s.view(), cam, opt, nullptr, &reused);
    EXPECT_TRUE(reused.depth.empty() && reused.depth_expected.empty());
    EXPECT_TRUE(SameBits(reused.rgb, fresh.rgb));
}

// RenderViews renders each view exactly as Render does; RenderViewsBackward sums the views' gradients in view
// order, whatever the thread count.
TEST(RasterizeTest, ViewBatchMatchesSingleViews) {
    const Camera base = testing::MakeCamera(64, 48, 1.0, 41);
    const FloatScene s = testing::ToFloat(testing::MakeSyntheticSplats(300, 2, 9, base));
    std::vector<Camera> cams;
    for (int v = 0; v < 5; ++v) cams.push_back(testing::MakeCamera(64 + 3 * v, 48, 1.0, 50 + v));
    RenderOptions opt;
    std::vector<RenderGradients> g(cams.size());
    GaussianGradients expected;
    for (size_t v = 0; v < cams.size(); ++v) {
        RenderState st;
        const RenderOutput out = Render(s.view(), cams[v], opt, &st);
        g[v].rgb.resize(out.rgb.size());
        for (size_t i = 0; i < g[v].rgb.size(); ++i) g[v].rgb[i] = std::cos(0.11f * i + v);
        g[v].alpha.assign(out.alpha.size(), 0.05f * v);
        GaussianGradients one;
        RenderBackward(s.view(), cams[v], opt, st, g[v], &one);
        if (expected.means.empty()) expected.Resize(s.view().count, s.view().sh_degree);
        for (size_t i = 0; i < one.means.size(); ++i) expected.means[i] += one.means[i];
        for (size_t i = 0; i < one.sh.size(); ++i) expected.sh[i] += one.sh[i];
        for (size_t i = 0; i < one.opacities.size(); ++i) expected.opacities[i] += one.opacities[i];
    }
    for (int threads : {1, 2, 0}) {
        std::unique_ptr<tbb::global_control> limit;
        if (threads > 0) {
            limit =
                std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, threads);
        }
        ViewBatch batch;
        RenderViews(s.view(), cams, opt, &batch);
        ASSERT_EQ(batch.outputs.size(), cams.size());
        for (size_t v = 0; v < cams.size(); ++v) {
            const RenderOutput single = Render(s.view(), cams[v], opt);
            EXPECT_TRUE(SameBits(batch.outputs[v].rgb, single.rgb)) << v;
            EXPECT_TRUE(SameBits(batch.outputs[v].depth_expected, single.depth_expected)) << v;
        }
        GaussianGradients grads;
        RenderViewsBackward(s.view(), cams, opt, g, &batch, &grads);
        EXPECT_TRUE(SameBits(grads.means, expected.means)) << threads;
        EXPECT_TRUE(SameBits(grads.sh, expected.sh)) << threads;
        EXPECT_TRUE(SameBits(grads.opacities, expected.opacities)) << threads;
    }
    std::vector<RenderGradients> too_few(2);
    GaussianGradients grads;
    ViewBatch batch;
    RenderViews(s.view(), cams, opt, &batch);
    EXPECT_THROW(RenderViewsBackward(s.view(), cams, opt, too_few, &batch, &grads), Error);
    GaussianGradients wrong;
    wrong.Resize(s.view().count + 1, s.view().sh_degree);
    std::vector<RenderGradients> none(cams.size());
    EXPECT_THROW(RenderViewsBackward(s.view(), cams, opt, none, &batch, &wrong), Error);
}

}  // namespace
}  // namespace gh::splat
