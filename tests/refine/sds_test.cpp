// The SDS arithmetic (noise schedule, weights, CFG and NFSD combination, seeded noise) and the analytic
// Gaussian-mixture prior against an independent evaluation of its closed form.
#include <gtest/gtest.h>

#include <cmath>
#include <numeric>

#include "io/error.h"
#include "refine/analytic_guidance.h"
#include "refine/guidance.h"

namespace gh::refine {
namespace {

TEST(NoiseSchedule, StableDiffusionScaledLinear) {
    const NoiseSchedule s;
    EXPECT_EQ(s.size(), 1000);
    EXPECT_NEAR(s.AlphaBar(0), 1 - 0.00085, 1e-12);
    // numpy: cumprod(1 − linspace(√0.00085, √0.012, 1000)²)[-1] (float64; float32 agrees to 1e-9).
    EXPECT_NEAR(s.AlphaBar(999), 0.004660098513077238, 1e-12);
    for (int t = 1; t < 1000; ++t) ASSERT_LT(s.AlphaBar(t), s.AlphaBar(t - 1));
}

TEST(SdsWeight, ThreeWeightings) {
    EXPECT_DOUBLE_EQ(SdsWeight(SdsWeighting::kSds, 0.25), 0.75);
    EXPECT_DOUBLE_EQ(SdsWeight(SdsWeighting::kUniform, 0.25), 1.0);
    EXPECT_DOUBLE_EQ(SdsWeight(SdsWeighting::kFantasia3d, 0.25), 0.5 * 0.75);
}

TEST(SeededNoise, ReproducibleAndStandardNormal) {
    std::vector<float> a, b, c;
    SeededNoise(42, 200001, &a);
    SeededNoise(42, 200001, &b);
    SeededNoise(43, 200001, &c);
    EXPECT_EQ(a, b);
    EXPECT_NE(a, c);
    const double mean = std::accumulate(a.begin(), a.end(), 0.0) / a.size();
    double var = 0, kurt = 0;
    for (float v : a) var += (v - mean) * (v - mean), kurt += std::pow(v - mean, 4);
    var /= a.size();
    kurt /= a.size() * var * var;
    EXPECT_NEAR(mean, 0, 5 / std::sqrt(a.size()));
    EXPECT_NEAR(var, 1, 0.01);
    EXPECT_NEAR(kurt, 3, 0.05);
}

TEST(CombineSds, SdsAndNfsdFollowTheirFormulas) {
    const float ec[] = {0.5f, -1.0f}, eu[] = {0.25f, 0.5f}, en[] = {1.0f, 2.0f}, noise[] = {0.1f, -0.2f};
    float g[2];
    SdsOptions o;
    o.guidance_scale = 10;
    const double ab = 0.36;  // w = 1 − ᾱ = 0.64
    double loss = CombineSds(o, 500, ab, 2, ec, eu, en, noise, 0.5, g);
    // sds: w·(ε_u + s(ε_c − ε_u) − ε)·scale
    EXPECT_NEAR(g[0], 0.64 * (0.25 + 10 * 0.25 - 0.1) * 0.5, 1e-6);
    EXPECT_NEAR(g[1], 0.64 * (0.5 + 10 * -1.5 + 0.2) * 0.5, 1e-6);
    EXPECT_NEAR(loss, 0.5 * (double(g[0]) * g[0] + double(g[1]) * g[1]), 1e-6 * loss);
    o.mode = SdsMode::kNfsd;
    CombineSds(o, 500, ab, 2, ec, eu, en, noise, 1.0, g);  // t ≥ 200: δ_D = ε_∅ − ε_neg
    EXPECT_NEAR(g[0], 0.64 * ((0.25 - 1.0) + 10 * 0.25), 1e-6);
    EXPECT_NEAR(g[1], 0.64 * ((0.5 - 2.0) + 10 * -1.5), 1e-6);
    CombineSds(o, 199, ab, 2, ec, eu, en, noise, 1.0, g);  // t < 200: δ_D = ε_∅, never the noise
    EXPECT_NEAR(g[0], 0.64 * (0.25 + 10 * 0.25), 1e-6);
    o.mode = SdsMode::kSds;
    o.grad_clip = 0.1;
    const float bad[] = {NAN, 1e30f};
    CombineSds(o, 500, ab, 2, bad, eu, en, noise, 1.0, g);
    EXPECT_EQ(g[0], 0.0f);        // NaN-cleaned
    EXPECT_FLOAT_EQ(g[1], 0.1f);  // clipped
}

// Two Gaussians seen by one camera; the reference cloud has known colours.
io::GaussianCloud TwoGaussians(float r, float g, float b) {
    io::GaussianCloud c;
    c.Resize(2, 0);
    const float xs[] = {-0.3f, 0.3f};
    for (int i = 0; i < 2; ++i) {
        c.means[3 * i] = xs[i];
        c.means[3 * i + 2] = 0;
        for (int k = 0; k < 3; ++k) c.log_scales[3 * i + k] = std::log(0.25f);
        c.opacities[i] = 3;
        const float rgb[] = {r, g, b};
        for (int k = 0; k < 3; ++k) c.sh[3 * i + k] = static_cast<float>((rgb[k] - 0.5) / io::kShC0);
    }
    return c;
}

TEST(AnalyticGuidance, MatchesTheClosedFormScore) {
    AnalyticOptions a;
    a.references = {TwoGaussians(0.9f, 0.2f, 0.1f), TwoGaussians(0.1f, 0.2f, 0.9f)};
    a.sigma = 0.3;  // wide, so both modes get weight
    a.sds.guidance_scale = 3;
    a.sds.weighting = SdsWeighting::kUniform;
    AnalyticGuidance guidance(a);
    ASSERT_EQ(guidance.num_modes(), 3);  // + the grey mode
    View view;
    view.camera = splat::OrbitCamera(0, 0, 3, Eigen::Vector3d::Zero(), 40, 16, 12);
    const io::GaussianCloud x_cloud = TwoGaussians(0.5f, 0.6f, 0.4f);
    const splat::RenderOutput x = splat::Render(splat::ViewOf(x_cloud), view.camera, {});
    GuidanceRequest req;
    req.width = 16;
    req.height = 12;
    GuidanceView gv;
    gv.view = &view;
    gv.rgb = x.rgb.data();
    gv.timestep = 700;
    gv.seed = 5;
    req.views = {gv};
    GuidanceResult res;
    guidance.Evaluate(req, &res);

    // Independent evaluation: modes rendered here, x' = 2x − 1, responsibilities and ε̂ in double.
    const int64_t n = 16 * 12 * 3;
    std::vector<std::vector<double>> mu;
    io::GaussianCloud grey = a.references[0];
    std::fill(grey.sh.begin(), grey.sh.end(), 0.0f);
    for (const io::GaussianCloud* c : {&a.references[0], &a.references[1], &grey}) {
        const auto r = splat::Render(splat::ViewOf(*c), view.camera, {});
        mu.emplace_back(r.rgb.begin(), r.rgb.end());
        for (double& v : mu.back()) v = 2 * v - 1;
    }
    const double ab = NoiseSchedule().AlphaBar(700), sa = std::sqrt(ab), sn = std::sqrt(1 - ab);
    const double s2 = ab * 0.09 + 1 - ab;
    std::vector<float> eps;
    SeededNoise(5, n, &eps);
    std::vector<double> z(n);
    for (int64_t i = 0; i < n; ++i) z[i] = sa * (2.0 * x.rgb[i] - 1) + sn * eps[i];
    auto eps_hat = [&](std::vector<int> modes) {
        std::vector<double> logw;
        for (int k : modes) {
            double d = 0;
            for (int64_t i = 0; i < n; ++i) d += (z[i] - sa * mu[k][i]) * (z[i] - sa * mu[k][i]);
            logw.push_back(-d / (2 * s2));
        }
        const double mx = *std::max_element(logw.begin(), logw.end());
        double sum = 0;
        for (double& l : logw) sum += l = std::exp(l - mx);
        std::vector<double> e(n, 0.0);
        for (size_t j = 0; j < modes.size(); ++j) {
            for (int64_t i = 0; i < n; ++i) e[i] += logw[j] / sum * sn / s2 * (z[i] - sa * mu[modes[j]][i]);
        }
        return e;
    };
    const auto ec = eps_hat({0}), eu = eps_hat({0, 1, 2});
    double worst = 0, norm = 0;
    for (int64_t i = 0; i < n; ++i) {
        const double expect = 2.0 * (eu[i] + 3 * (ec[i] - eu[i]) - eps[i]);  // ×2: x' = 2x − 1, batch of 1
        worst = std::max(worst, std::abs(res.grad_rgb[0][i] - expect));
        norm = std::max(norm, std::abs(expect));
    }
    EXPECT_GT(norm, 0.1);
    EXPECT_LT(worst, 1e-4 * norm);
}

TEST(AnalyticGuidance, SdsPullsTowardTheConditionalMode) {
    // The expected gradient at x is ∝ (x − μ₀) for one narrow mode: ε̂ − ε = √ᾱ√(1−ᾱ)/s² (x' − μ') + small
    // noise.
    AnalyticOptions a;
    a.references = {TwoGaussians(0.9f, 0.2f, 0.1f)};
    a.grey_mode = false;
    a.sigma = 1e-3;
    a.sds.guidance_scale = 1;
    AnalyticGuidance guidance(a);
    View view;
    view.camera = splat::OrbitCamera(0, 0, 3, Eigen::Vector3d::Zero(), 40, 16, 12);
    const io::GaussianCloud x_cloud = TwoGaussians(0.5f, 0.6f, 0.4f);
    const splat::RenderOutput x = splat::Render(splat::ViewOf(x_cloud), view.camera, {});
    const std::vector<float> mode = guidance.Mode(view.camera);
    GuidanceRequest req{16, 12, 0, "", {}};
    req.views.resize(1);
    req.views[0].view = &view;
    req.views[0].rgb = x.rgb.data();
    req.views[0].timestep = 300;
    GuidanceResult res;
    guidance.Evaluate(req, &res);
    double dot = 0, nx = 0, ng = 0;
    for (size_t i = 0; i < x.rgb.size(); ++i) {
        dot += res.grad_rgb[0][i] * (x.rgb[i] - mode[i]);
        nx += std::pow(x.rgb[i] - mode[i], 2);
        ng += std::pow(res.grad_rgb[0][i], 2);
    }
    EXPECT_GT(dot / std::sqrt(nx * ng), 0.999);  // the noise cancels: the gradient points along x − μ₀
}

TEST(Psnr, KnownValues) {
    const float a[] = {0.5f, 0.5f}, b[] = {0.6f, 0.4f};
    EXPECT_NEAR(Psnr(a, b, 2), 20.0, 1e-5);
    EXPECT_EQ(Psnr(a, a, 2), 200.0);
}

}  // namespace
}  // namespace gh::refine
