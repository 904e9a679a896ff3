// Backward pass: the double instantiation of the kernel against central finite differences of the dense
// double reference (independent code), and the float kernel against the double kernel.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>
#include <string>

#include "reference_renderer.h"
#include "splat/rasterize.h"
#include "splat/rasterize_internal.h"

namespace gh::splat {
namespace {

using testing::Scene;

struct Weights {
    std::vector<double> rgb, alpha, depth, depth_expected;
};

Weights RandomWeights(const Camera& cam, uint64_t seed, bool rgb, bool alpha, bool depth, bool ed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n(0, 1);
    const size_t pixels = static_cast<size_t>(cam.width) * cam.height;
    Weights w;
    auto fill = [&](std::vector<double>* v, size_t size, bool on) {
        v->assign(size, 0);
        if (on) {
            for (auto& x : *v) x = n(rng);
        }
    };
    fill(&w.rgb, pixels * 3, rgb);
    fill(&w.alpha, pixels, alpha);
    fill(&w.depth, pixels, depth);
    fill(&w.depth_expected, pixels, ed);
    return w;
}

double Loss(const testing::ReferenceImages& img, const Weights& w) {
    double l = 0;
    for (size_t i = 0; i < img.rgb.size(); ++i) l += w.rgb[i] * img.rgb[i];
    for (size_t i = 0; i < img.alpha.size(); ++i) {
        l += w.alpha[i] * img.alpha[i] + w.depth[i] * img.depth[i] + w.depth_expected[i] * img.depth_expected[i];
    }
    return l;
}

internal::GaussiansT<double> ViewD(const Scene& s) {
    internal::GaussiansT<double> g;
    g.count = s.size();
    g.sh_degree = s.sh_degree;
    g.means = s.means.data();
    g.log_scales = s.log_scales.data();
    g.quats = s.quats.data();
    g.opacities = s.opacities.data();
    g.sh = s.sh.data();
    return g;
}

internal::GradsT<double> BackwardDouble(const Scene& s, const Camera& cam, const RenderOptions& opt,
                                        const Weights& w, internal::ImagesT<double>* images) {
    internal::StateT<double> state;
    internal::RenderT<double>(ViewD(s), cam, opt, images, &state);
    internal::GradImagesT<double> g;
    g.rgb = w.rgb.data();
    g.alpha = w.alpha.data();
    g.depth = w.depth.data();
    g.depth_expected = w.depth_expected.data();
    internal::GradsT<double> grads;
    internal::RenderBackwardT<double>(ViewD(s), cam, opt, state, g, &grads);
    return grads;
}

struct Stats {
    int compared = 0, unstable = 0, nonzero = 0;
};

// Central differences of the reference loss, step h and 2h; components where the two disagree (a pixel
// crossed the 1/255 cutoff) are counted as unstable and skipped.
void CheckAgainstFd(const Scene& scene, const Camera& cam, const RenderOptions& opt, const Weights& w,
                    const std::string& label, Stats* stats) {
    internal::ImagesT<double> images;
    const internal::GradsT<double> grads = BackwardDouble(scene, cam, opt, w, &images);
    // The double kernel itself reproduces the reference.
    const testing::ReferenceImages ref = testing::RenderReference(scene, cam, opt);
    for (size_t i = 0; i < ref.rgb.size(); ++i) ASSERT_NEAR(images.rgb[i], ref.rgb[i], 1e-9) << label;
    for (size_t i = 0; i < ref.alpha.size(); ++i) {
        ASSERT_NEAR(images.depth_expected[i], ref.depth_expected[i], 1e-9) << label;
    }
    struct Kind {
        const char* name;
        std::vector<double> Scene::*param;
        const std::vector<double>* grad;
    };
    const Kind kinds[] = {{"means", &Scene::means, &grads.means},
                          {"log_scales", &Scene::log_scales, &grads.log_scales},
                          {"quats", &Scene::quats, &grads.quats},
                          {"opacities", &Scene::opacities, &grads.opacities},
                          {"sh", &Scene::sh, &grads.sh}};
    for (const Kind& kind : kinds) {
        const size_t size = (scene.*kind.param).size();
        ASSERT_EQ(kind.grad->size(), size) << kind.name;
        for (size_t j = 0; j < size; ++j) {
            auto fd = [&](double h) {
                Scene s = scene;
                (s.*kind.param)[j] += h;
                const double plus = Loss(testing::RenderReference(s, cam, opt), w);
                (s.*kind.param)[j] -= 2 * h;
                const double minus = Loss(testing::RenderReference(s, cam, opt), w);
                return (plus - minus) / (2 * h);
            };
            const double h = 1e-6;
            const double fd1 = fd(h), fd2 = fd(2 * h);
            const double tol = 1e-6 + 2e-5 * std::max(std::abs(fd1), std::abs((*kind.grad)[j]));
            if (std::abs(fd1 - fd2) > tol) {
                ++stats->unstable;
                continue;
            }
            ++stats->compared;
            stats->nonzero += std::abs(fd1) > 1e-6;
            EXPECT_NEAR((*kind.grad)[j], fd1, tol) << label << " " << kind.name << "[" << j << "]";
        }
    }
}

struct GradCase {
    int count, degree;
    bool antialiased;
    uint64_t seed;
    bool rgb, alpha, depth, ed;
};

class GradientFd : public ::testing::TestWithParam<GradCase> {};

TEST_P(GradientFd, DoubleKernelMatchesFiniteDifferences) {
    const GradCase gc = GetParam();
    const Camera cam = testing::MakeCamera(32, 24, 1.2, gc.seed);
    testing::SceneParams params;
    params.max_opacity = 0.33;  // no α clamp, no early stop, nothing outside the 3σ box reaches 1/255
    params.min_scale = 0.05;
    params.max_scale = 0.25;
    const Scene scene = testing::MakeSyntheticSplats(gc.count, gc.degree, gc.seed + 100, cam, params);
    RenderOptions opt;
    opt.antialiased = gc.antialiased;
    opt.background = Eigen::Vector3f(0.2f, 0.5f, 0.8f);
    const Weights w = RandomWeights(cam, gc.seed + 200, gc.rgb, gc.alpha, gc.depth, gc.ed);
    Stats stats;
    CheckAgainstFd(scene, cam, opt, w, "seed " + std::to_string(gc.seed), &stats);
    EXPECT_LE(stats.unstable, stats.compared / 50 + 1);
    EXPECT_GT(stats.nonzero, stats.compared / 8);
    std::printf("compared %d, unstable %d, nonzero %d\n", stats.compared, stats.unstable, stats.nonzero);
}

INSTANTIATE_TEST_SUITE_P(RandomScenes, GradientFd,
                         ::testing::Values(GradCase{5, 0, false, 1, true, false, false, false},
                                           GradCase{8, 1, false, 2, true, true, true, true},
                                           GradCase{12, 2, true, 3, true, true, true, true},
                                           GradCase{20, 3, false, 4, true, true, true, true},
                                           GradCase{10, 3, true, 5, false, true, false, false},
                                           GradCase{10, 0, false, 6, false, false, true, false},
                                           GradCase{10, 1, false, 7, false, false, false, true}));

TEST(GradientTest, DegenerateScenes) {
    const Camera cam = testing::MakeCamera(32, 24, 1.2, 31);
    testing::SceneParams params;
    params.max_opacity = 0.33;
    params.margin = 0.3;  // many partly off-screen
    Scene scene = testing::MakeSyntheticSplats(12, 2, 32, cam, params);
    for (int i = 0; i < 4; ++i) scene.log_scales[i * 3 + i % 3] = std::log(1e-4);  // nearly flat
    // One Gaussian far outside the field of view (clamped Jacobian) whose wide footprint still reaches in.
    {
        const double z = 3;
        const Eigen::Vector3d p(1.3 * 1.6 * cam.width / (2 * cam.fx) * z, 0.2, z);
        const Eigen::Vector3d m = cam.rotation().transpose() * (p - cam.translation());
        for (int k = 0; k < 3; ++k) scene.means[11 * 3 + k] = m[k];
        scene.log_scales[11 * 3 + 0] = std::log(1.2);
        scene.log_scales[11 * 3 + 1] = std::log(0.3);
        scene.log_scales[11 * 3 + 2] = std::log(0.5);
    }
    const Weights w = RandomWeights(cam, 33, true, true, true, true);
    for (bool aa : {false, true}) {
        RenderOptions opt;
        opt.antialiased = aa;
        opt.background = Eigen::Vector3f(1, 1, 1);
        Stats stats;
        CheckAgainstFd(scene, cam, opt, w, aa ? "degenerate aa" : "degenerate", &stats);
        std::printf("compared %d, unstable %d, nonzero %d\n", stats.compared, stats.unstable, stats.nonzero);
        EXPECT_LE(stats.unstable, stats.compared / 50 + 1);
    }
}

TEST(GradientTest, FloatKernelMatchesDoubleKernel) {
    for (uint64_t seed : {41, 42, 43}) {
        const Camera cam = testing::MakeCamera(61, 47, 1.1, seed);
        testing::SceneParams params;
        params.max_opacity = 0.8;
        const Scene scene = testing::MakeSyntheticSplats(60, static_cast<int>(seed % 4), seed, cam, params);
        RenderOptions opt;
        opt.antialiased = seed == 42;
        opt.background = Eigen::Vector3f(0.3f, 0.3f, 0.3f);
        const Weights w = RandomWeights(cam, seed, true, true, true, true);
        internal::ImagesT<double> images;
        const internal::GradsT<double> gd = BackwardDouble(scene, cam, opt, w, &images);
        const testing::FloatScene fs = testing::ToFloat(scene);
        RenderState state;
        Render(fs.view(), cam, opt, &state);
        auto to_float = [](const std::vector<double>& v) { return std::vector<float>(v.begin(), v.end()); };
        RenderGradients g;
        g.rgb = to_float(w.rgb);
        g.alpha = to_float(w.alpha);
        g.depth = to_float(w.depth);
        g.depth_expected = to_float(w.depth_expected);
        GaussianGradients gf;
        RenderBackward(fs.view(), cam, opt, state, g, &gf);
        auto compare = [&](const std::vector<float>& f, const std::vector<double>& d, const char* name) {
            ASSERT_EQ(f.size(), d.size());
            double scale = 0;
            for (double x : d) scale = std::max(scale, std::abs(x));
            for (size_t i = 0; i < f.size(); ++i) {
                EXPECT_NEAR(f[i], d[i], 2e-3 * std::abs(d[i]) + 1e-4 * scale) << name << "[" << i << "] seed " << seed;
            }
        };
        compare(gf.means, gd.means, "means");
        compare(gf.log_scales, gd.log_scales, "log_scales");
        compare(gf.quats, gd.quats, "quats");
        compare(gf.opacities, gd.opacities, "opacities");
        compare(gf.sh, gd.sh, "sh");
    }
}

TEST(GradientTest, GradientsAccumulate) {
    const Camera cam = testing::MakeCamera(32, 24, 1.2, 51);
    const testing::FloatScene fs = testing::ToFloat(testing::MakeSyntheticSplats(10, 1, 52, cam));
    RenderState state;
    const RenderOutput out = Render(fs.view(), cam, {}, &state);
    RenderGradients g;
    g.alpha.assign(out.alpha.size(), 1.f);
    GaussianGradients once, twice;
    RenderBackward(fs.view(), cam, {}, state, g, &once);
    RenderBackward(fs.view(), cam, {}, state, g, &twice);
    RenderBackward(fs.view(), cam, {}, state, g, &twice);
    for (size_t i = 0; i < once.means.size(); ++i) EXPECT_FLOAT_EQ(twice.means[i], 2 * once.means[i]);
}

}  // namespace
}  // namespace gh::splat
