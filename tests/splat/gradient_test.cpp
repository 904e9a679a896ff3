// Backward pass: the double instantiation of the kernel against central finite differences of the dense
// double reference (independent code), and the float kernel against the double kernel; random scenes below
// the 0.99 clamp, then the corners (GradientCorners): the clamp, the 1/255 cut, the early stop, saturated
// pixels and the colour clamp, where the documented convention (no gradient through any of them) is checked
// exactly.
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
        l += w.alpha[i] * img.alpha[i] + w.depth[i] * img.depth[i] +
             w.depth_expected[i] * img.depth_expected[i];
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

// The float kernel (the one production runs, in whichever ISA variant the CPU and GH_SPLAT_NO_* select).
GaussianGradients BackwardFloat(const Scene& s, const Camera& cam, const RenderOptions& opt,
                                const Weights& w) {
    const testing::FloatScene fs = testing::ToFloat(s);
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
    return gf;
}

void ExpectFloatNearDouble(const GaussianGradients& gf, const internal::GradsT<double>& gd,
                           const std::string& label) {
    auto compare = [&](const std::vector<float>& f, const std::vector<double>& d, const char* name) {
        ASSERT_EQ(f.size(), d.size());
        double scale = 0;
        for (double x : d) scale = std::max(scale, std::abs(x));
        for (size_t i = 0; i < f.size(); ++i) {
            EXPECT_NEAR(f[i], d[i], 2e-3 * std::abs(d[i]) + 1e-4 * scale)
                << name << "[" << i << "] " << label;
        }
    };
    compare(gf.means, gd.means, "means");
    compare(gf.log_scales, gd.log_scales, "log_scales");
    compare(gf.quats, gd.quats, "quats");
    compare(gf.opacities, gd.opacities, "opacities");
    compare(gf.sh, gd.sh, "sh");
}

struct Stats {
    int compared = 0, unstable = 0, nonzero = 0;
};

// Central differences of the reference loss, step h and 2h; components where the two disagree (a pixel
// crossed the 1/255 cutoff) are counted as unstable and skipped. With `fates` (the trace of `scene`), every
// one of those renders must also give every (Gaussian, pixel) pair the same fate: no step crosses the clamp,
// the cut, the early stop or a box edge, so the differences are taken on one smooth piece of the renderer.
void CheckAgainstFd(const Scene& scene, const Camera& cam, const RenderOptions& opt, const Weights& w,
                    const std::string& label, Stats* stats, const testing::ReferenceTrace* fates = nullptr) {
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
            auto render = [&](const Scene& s) {
                if (!fates) return testing::RenderReference(s, cam, opt);
                testing::ReferenceTrace tr;
                testing::ReferenceImages img = testing::RenderReference(s, cam, opt, &tr);
                EXPECT_TRUE(tr.fate == fates->fate)
                    << label << " " << kind.name << "[" << j << "]: a step changes a fate";
                return img;
            };
            auto fd = [&](double h) {
                Scene s = scene;
                (s.*kind.param)[j] += h;
                const double plus = Loss(render(s), w);
                (s.*kind.param)[j] -= 2 * h;
                const double minus = Loss(render(s), w);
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
                                           GradCase{10, 1, false, 7, false, false, false, true}),
                         // (named by seed: the default name prints the struct's bytes, padding included)
                         [](const ::testing::TestParamInfo<GradCase>& info) {
                             return "seed" + std::to_string(info.param.seed);
                         });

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
        ExpectFloatNearDouble(BackwardFloat(scene, cam, opt, w), gd, "seed " + std::to_string(seed));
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

// ---- The corners: the 0.99 α clamp, the 1/255 cut, the early stop (T < 1e-4), saturated pixels ----
//
// Central differences are the derivative only away from those thresholds, so each corner scene is placed
// clear of them (means at chosen sub-pixel offsets) and CheckCornerScene proves it: every FD render (h = 1e-6
// and 2h on one parameter) must give every (Gaussian, pixel) pair the fate of the unperturbed scene, and h
// and 2h must agree on every component (none is skipped). Separately, the scene's distances to each threshold
// (the trace's margins) must exceed kFloatMargin, so the float kernel's rounding (≈ 1e-6 relative) takes the
// same decisions as the double one and the two can be compared. |ln(x / threshold)| for the cut, the clamp
// and the stop; pixels for the boxes; absolute for colours.
constexpr double kFloatMargin = 1e-4;

void CheckMargins(const testing::ReferenceTrace& tr, const std::string& label) {
    std::printf("%s margins: cut %.3g clamp %.3g stop %.3g box %.3g radius %.3g colour %.3g\n", label.c_str(),
                tr.cut, tr.clamp, tr.stop, tr.box, tr.radius, tr.colour);
    EXPECT_GT(tr.cut, kFloatMargin) << label << ": a pair sits on the 1/255 cut";
    EXPECT_GT(tr.clamp, kFloatMargin) << label << ": a pair sits on the 0.99 clamp";
    EXPECT_GT(tr.stop, kFloatMargin) << label << ": a pixel sits on the early-stop threshold";
    EXPECT_GT(tr.box, kFloatMargin) << label << ": a reachable pixel sits on a box edge";
    EXPECT_GT(tr.radius, kFloatMargin) << label << ": a box radius sits on an integer";
    EXPECT_GT(tr.colour, kFloatMargin) << label << ": a colour sits on its clamp at 0";
}

// FD of every component against the double kernel with none skipped and no fate changed by a step, then the
// float kernel against the double.
void CheckCornerScene(const Scene& scene, const Camera& cam, const RenderOptions& opt, const Weights& w,
                      const testing::ReferenceTrace& tr, const std::string& label) {
    Stats stats;
    CheckAgainstFd(scene, cam, opt, w, label, &stats, &tr);
    std::printf("%s: compared %d, unstable %d, nonzero %d\n", label.c_str(), stats.compared, stats.unstable,
                stats.nonzero);
    EXPECT_EQ(stats.unstable, 0) << label;
    EXPECT_GT(stats.nonzero, stats.compared / 8) << label;
    internal::ImagesT<double> images;
    ExpectFloatNearDouble(BackwardFloat(scene, cam, opt, w), BackwardDouble(scene, cam, opt, w, &images),
                          label);
}

// One Gaussian whose mean projects to pixel (u, v) at view depth z: world scales `scale`, a random
// orientation, opacity `o` (stored as its logit) and the view-independent colour `rgb` (SH DC), higher SH
// terms small.
void AddGaussian(Scene* s, const Camera& cam, double u, double v, double z, const Eigen::Vector3d& scale,
                 double o, const Eigen::Vector3d& rgb, std::mt19937_64* rng) {
    std::normal_distribution<double> normal(0, 1);
    const Eigen::Vector3d p((u - cam.cx) / cam.fx * z, (v - cam.cy) / cam.fy * z, z);
    const Eigen::Vector3d m = cam.rotation().transpose() * (p - cam.translation());
    for (int c = 0; c < 3; ++c) s->means.push_back(m[c]);
    for (int c = 0; c < 3; ++c) s->log_scales.push_back(std::log(scale[c]));
    for (int c = 0; c < 4; ++c) s->quats.push_back(normal(*rng));
    s->opacities.push_back(std::log(o / (1 - o)));
    for (int k = 0; k < s->num_sh(); ++k) {
        for (int c = 0; c < 3; ++c) {
            s->sh.push_back(k == 0 ? (rgb[c] - 0.5) / 0.28209479177387814 : 0.05 * normal(*rng));
        }
    }
}

// Weights kept only on the pixels where Gaussian `gaussian` has fate `fate`.
Weights MaskTo(const Weights& w, const testing::ReferenceTrace& tr, int64_t gaussian, testing::Fate fate) {
    Weights m = w;
    for (int64_t p = 0; p < tr.pixels; ++p) {
        if (tr.At(gaussian, p) == fate) continue;
        for (int c = 0; c < 3; ++c) m.rgb[p * 3 + c] = 0;
        m.alpha[p] = m.depth[p] = m.depth_expected[p] = 0;
    }
    return m;
}

int64_t CountFate(const testing::ReferenceTrace& tr, int64_t gaussian, testing::Fate fate) {
    int64_t n = 0;
    for (int64_t p = 0; p < tr.pixels; ++p) n += tr.At(gaussian, p) == fate;
    return n;
}

// Gaussian i's gradient in the parameter kinds named by `kinds` ("m" means, "s" log-scales, "q" quaternions,
// "o" opacity, "c" SH) must be exactly zero, in the double kernel and in the float kernel.
template <typename Grads>
void ExpectExactlyZero(const Grads& g, int64_t i, int num_sh, const std::string& kinds,
                       const std::string& label) {
    auto zero = [&](const auto& v, int64_t begin, int64_t n, const char* name) {
        for (int64_t k = begin; k < begin + n; ++k)
            EXPECT_EQ(v[k], 0) << label << " " << name << "[" << k << "]";
    };
    if (kinds.find('m') != std::string::npos) zero(g.means, i * 3, 3, "means");
    if (kinds.find('s') != std::string::npos) zero(g.log_scales, i * 3, 3, "log_scales");
    if (kinds.find('q') != std::string::npos) zero(g.quats, i * 4, 4, "quats");
    if (kinds.find('o') != std::string::npos) zero(g.opacities, i, 1, "opacities");
    if (kinds.find('c') != std::string::npos) zero(g.sh, i * num_sh * 3, num_sh * 3, "sh");
}

// Opacities 0.996–0.9999, so α is clamped at the cores (raw α > 0.99 only within ≈ 0.14σ of the mean), σ from
// 2 to 7 px, some overlapping; box edges matter here (α at 3σ is ≈ 0.011 > 1/255).
Scene ClampScene(const Camera& cam) {
    std::mt19937_64 rng(61);
    Scene s;
    s.sh_degree = 1;
    AddGaussian(&s, cam, 10.54, 9.5, 2.5, {0.45, 0.4, 0.35}, 0.9999, {0.9, 0.3, 0.2}, &rng);
    AddGaussian(&s, cam, 21.33, 13.61, 3.5, {0.6, 0.55, 0.5}, 0.9995, {0.2, 0.8, 0.3}, &rng);
    AddGaussian(&s, cam, 16.56, 6.29, 2.2, {0.12, 0.1, 0.15}, 0.998, {0.3, 0.3, 0.9}, &rng);
    AddGaussian(&s, cam, 13.61, 16.36, 2.0, {0.2, 0.25, 0.15}, 0.997, {0.7, 0.7, 0.1}, &rng);
    AddGaussian(&s, cam, 25.35, 5.46, 4.0, {0.3, 0.3, 0.3}, 0.9995, {0.5, 0.1, 0.6}, &rng);
    AddGaussian(&s, cam, 5.03, 20.19, 3.0, {0.15, 0.1, 0.12}, 0.996, {0.1, 0.9, 0.9}, &rng);
    return s;
}

TEST(GradientCorners, ClampedCoresMatchFiniteDifferences) {
    const Camera cam = testing::MakeCamera(32, 24, 1.2, 60);
    const Scene scene = ClampScene(cam);
    for (bool aa : {false, true}) {
        RenderOptions opt;
        opt.antialiased = aa;
        opt.background = Eigen::Vector3f(0.2f, 0.5f, 0.8f);
        const std::string label = aa ? "clamp aa" : "clamp";
        testing::ReferenceTrace tr;
        testing::RenderReference(scene, cam, opt, &tr);
        CheckMargins(tr, label);
        EXPECT_GE(tr.Count(testing::Fate::kClamped), aa ? 2 : 6) << label;  // ρ < 1 shrinks the clamped cores
        CheckCornerScene(scene, cam, opt, RandomWeights(cam, 62, true, true, true, true), tr, label);
    }
}

// No gradient through the clamp: with the loss on the pixels where a Gaussian is clamped only, its opacity,
// scales and orientation get exactly zero (its α there is 0.99 whatever they are); its mean still moves the
// depth and the SH direction, and its colour still counts.
TEST(GradientCorners, NoGradientThroughTheClamp) {
    const Camera cam = testing::MakeCamera(32, 24, 1.2, 60);
    const Scene scene = ClampScene(cam);
    RenderOptions opt;
    opt.background = Eigen::Vector3f(0.2f, 0.5f, 0.8f);
    testing::ReferenceTrace tr;
    testing::RenderReference(scene, cam, opt, &tr);
    CheckMargins(tr, "clamp");
    const Weights w = RandomWeights(cam, 63, true, true, true, true);
    int checked = 0;
    for (int64_t i = 0; i < scene.size(); ++i) {
        if (CountFate(tr, i, testing::Fate::kClamped) == 0) continue;
        ++checked;
        const std::string label = "clamped pixels of Gaussian " + std::to_string(i);
        const Weights masked = MaskTo(w, tr, i, testing::Fate::kClamped);
        internal::ImagesT<double> images;
        const internal::GradsT<double> gd = BackwardDouble(scene, cam, opt, masked, &images);
        const GaussianGradients gf = BackwardFloat(scene, cam, opt, masked);
        ExpectExactlyZero(gd, i, scene.num_sh(), "sqo", label + " (double)");
        ExpectExactlyZero(gf, i, scene.num_sh(), "sqo", label + " (float)");
        EXPECT_NE(gd.sh[i * scene.num_sh() * 3], 0) << label;
        EXPECT_NE(gd.means[i * 3] * gd.means[i * 3 + 1] * gd.means[i * 3 + 2], 0) << label;
        CheckCornerScene(scene, cam, opt, masked, tr, label);
    }
    EXPECT_GE(checked, 4);
}

// α just over 1/255 at one pixel (a narrow Gaussian, opacity 1.15/255, its mean 0.22 px from a pixel centre:
// α = 1.09/255), under it at every pixel centre (a pixel corner as its mean: α = 0.78/255 at the nearest
// four), and a broad one at 1.6/255 whose α ≥ 1/255 region has pixels on both sides of its edge; behind a
// semi-transparent one, so the cut pairs also sit behind other contributions.
TEST(GradientCorners, AlphaCutMatchesFiniteDifferences) {
    const Camera cam = testing::MakeCamera(32, 24, 1.2, 70);
    std::mt19937_64 rng(71);
    Scene scene;
    scene.sh_degree = 0;
    AddGaussian(&scene, cam, 8.75, 8.56, 3.0, {0.03, 0.03, 0.03}, 1.15 / 255, {0.9, 0.2, 0.4}, &rng);
    AddGaussian(&scene, cam, 19.89, 14.0, 3.0, {0.05, 0.05, 0.05}, 1.1 / 255, {0.1, 0.9, 0.4}, &rng);
    AddGaussian(&scene, cam, 16.48, 11.81, 2.5, {0.3, 0.2, 0.25}, 1.6 / 255, {0.8, 0.8, 0.2}, &rng);
    AddGaussian(&scene, cam, 11.97, 8.27, 2.0, {0.15, 0.12, 0.1}, 0.5, {0.3, 0.5, 0.9}, &rng);
    const Weights w = RandomWeights(cam, 72, true, true, true, true);
    for (bool aa : {false, true}) {
        RenderOptions opt;
        opt.antialiased = aa;
        opt.background = Eigen::Vector3f(1, 1, 1);
        const std::string label = aa ? "cut aa" : "cut";
        testing::ReferenceTrace tr;
        testing::RenderReference(scene, cam, opt, &tr);
        CheckMargins(tr, label);
        if (!aa) {  // (ρ < 1 lowers the small Gaussians' α below the cut everywhere)
            EXPECT_EQ(CountFate(tr, 0, testing::Fate::kUsed), 1) << label;
        }
        EXPECT_EQ(CountFate(tr, 1, testing::Fate::kUsed), 0) << label;
        EXPECT_GE(CountFate(tr, 2, testing::Fate::kUsed), 10) << label;
        EXPECT_GE(CountFate(tr, 2, testing::Fate::kCut), 10) << label;
        CheckCornerScene(scene, cam, opt, w, tr, label);
        // Under the cut everywhere: exactly no gradient.
        internal::ImagesT<double> images;
        ExpectExactlyZero(BackwardDouble(scene, cam, opt, w, &images), 1, scene.num_sh(), "msqoc", label);
        ExpectExactlyZero(BackwardFloat(scene, cam, opt, w), 1, scene.num_sh(), "msqoc", label);
    }
}

// Saturated pixels: opaque layers (a near-flat front one clamped at 0.99 over the middle of the image, then
// 0.97, 0.95, 0.9) stop most pixels early (T(1 − α) < 1e-4), at the third or the fourth layer; a small
// Gaussian behind all of them is hidden at every pixel of its box, and the second layer's red is negative
// (clamped to 0).
TEST(GradientCorners, EarlyStopMatchesFiniteDifferences) {
    const Camera cam = testing::MakeCamera(32, 24, 1.2, 80);
    std::mt19937_64 rng(81);
    Scene scene;
    scene.sh_degree = 1;
    AddGaussian(&scene, cam, 16.17, 11.73, 2.0, {1.2, 1.1, 1.0}, 0.9999, {0.9, 0.6, 0.3}, &rng);
    AddGaussian(&scene, cam, 14.62, 12.31, 2.6, {1.0, 0.9, 1.1}, 0.97, {-0.2, 0.7, 0.3}, &rng);
    AddGaussian(&scene, cam, 17.71, 10.86, 3.2, {0.9, 0.8, 0.85}, 0.95, {0.3, 0.3, 0.9}, &rng);
    AddGaussian(&scene, cam, 15.54, 11.97, 3.8, {0.9, 0.95, 0.8}, 0.9, {0.6, 0.9, 0.2}, &rng);
    AddGaussian(&scene, cam, 15.84, 12.0, 4.4, {0.02, 0.02, 0.02}, 0.9, {0.5, 0.5, 0.5}, &rng);
    const Weights w = RandomWeights(cam, 82, true, true, true, true);
    for (bool aa : {false, true}) {
        RenderOptions opt;
        opt.antialiased = aa;
        opt.background = Eigen::Vector3f(0.2f, 0.5f, 0.8f);
        const std::string label = aa ? "stop aa" : "stop";
        testing::ReferenceTrace tr;
        const testing::ReferenceImages ref = testing::RenderReference(scene, cam, opt, &tr);
        CheckMargins(tr, label);
        EXPECT_GE(tr.Count(testing::Fate::kStopper), 40) << label;
        EXPECT_GE(CountFate(tr, 0, testing::Fate::kClamped), 10) << label;
        EXPECT_GT(CountFate(tr, 4, testing::Fate::kBehind), 0) << label;
        for (testing::Fate f :
             {testing::Fate::kCut, testing::Fate::kUsed, testing::Fate::kClamped, testing::Fate::kStopper}) {
            EXPECT_EQ(CountFate(tr, 4, f), 0) << label << ": the hidden Gaussian reaches a pixel";
        }
        int saturated = 0;
        for (double a : ref.alpha) saturated += a > 0.999;
        EXPECT_GE(saturated, 40) << label;
        CheckCornerScene(scene, cam, opt, w, tr, label);
        internal::ImagesT<double> images;
        const internal::GradsT<double> gd = BackwardDouble(scene, cam, opt, w, &images);
        const GaussianGradients gf = BackwardFloat(scene, cam, opt, w);
        // Behind the early stop everywhere: exactly no gradient.
        ExpectExactlyZero(gd, 4, scene.num_sh(), "msqoc", label + " hidden (double)");
        ExpectExactlyZero(gf, 4, scene.num_sh(), "msqoc", label + " hidden (float)");
        // The clamped red channel of Gaussian 1: exactly no gradient to its red SH coefficients.
        for (int k = 0; k < scene.num_sh(); ++k) {
            EXPECT_EQ(gd.sh[(1 * scene.num_sh() + k) * 3 + 0], 0) << label << " red sh " << k;
            EXPECT_EQ(gf.sh[(1 * scene.num_sh() + k) * 3 + 0], 0) << label << " red sh " << k;
            EXPECT_NE(gd.sh[(1 * scene.num_sh() + k) * 3 + 1], 0) << label << " green sh " << k;
        }
    }
}

}  // namespace
}  // namespace gh::splat
