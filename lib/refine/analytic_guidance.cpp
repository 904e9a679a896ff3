#include "refine/analytic_guidance.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "io/error.h"

namespace gh::refine {

struct AnalyticGuidance::Impl {
    AnalyticOptions options;
    std::vector<io::GaussianCloud> modes;  // references, then the grey copy
    NoiseSchedule schedule;
    // Per-iteration scratch, reused.
    std::vector<splat::RenderOutput> mode_renders;
    std::vector<float> noise, z, eps_cond, eps_uncond, eps_neg;
};

AnalyticGuidance::AnalyticGuidance(AnalyticOptions options) : impl_(std::make_unique<Impl>()) {
    if (options.references.empty()) throw UsageError("--guide analytic needs at least one --reference PLY");
    if (!(options.sigma > 0) || !std::isfinite(options.sigma)) throw UsageError("--sigma must be positive");
    impl_->modes = options.references;
    if (options.grey_mode) {
        io::GaussianCloud grey = options.references[0];
        std::fill(grey.sh.begin(), grey.sh.end(), 0.0f);  // colour 0.5 everywhere
        impl_->modes.push_back(std::move(grey));
    }
    impl_->options = std::move(options);
}

AnalyticGuidance::~AnalyticGuidance() = default;

int AnalyticGuidance::num_modes() const { return static_cast<int>(impl_->modes.size()); }

std::vector<float> AnalyticGuidance::Mode(const splat::Camera& camera) const {
    return splat::Render(splat::ViewOf(impl_->modes[0]), camera, impl_->options.render).rgb;
}

void AnalyticGuidance::Evaluate(const GuidanceRequest& request, GuidanceResult* result) {
    Impl& m = *impl_;
    const int B = static_cast<int>(request.views.size());
    const int64_t n = int64_t{request.width} * request.height * 3;
    const int K = static_cast<int>(m.modes.size());
    result->grad_rgb.resize(B);
    result->grad_depth.clear();
    result->loss.assign(B, 0.0);
    m.mode_renders.resize(K);
    double psnr_sum = 0;
    for (int b = 0; b < B; ++b) {
        const GuidanceView& gv = request.views[b];
        const splat::Camera& camera = gv.view->camera;
        for (int k = 0; k < K; ++k) {
            splat::Render(splat::ViewOf(m.modes[k]), camera, m.options.render, nullptr, &m.mode_renders[k]);
        }
        const double ab = m.schedule.AlphaBar(gv.timestep);
        const double sa = std::sqrt(ab), sn = std::sqrt(1 - ab);
        const double s2 = ab * m.options.sigma * m.options.sigma + (1 - ab);
        SeededNoise(gv.seed, n, &m.noise);
        m.z.resize(n);
        for (int64_t i = 0; i < n; ++i)
            m.z[i] = static_cast<float>(sa * (2.0 * gv.rgb[i] - 1.0) + sn * m.noise[i]);
        // Squared distances of z_t to each noised mode, in double (a 512² image has 786k terms).
        std::vector<double> d2(K, 0.0);
        tbb::parallel_for(0, K, [&](int k) {
            const float* mu = m.mode_renders[k].rgb.data();
            double acc = 0;
            for (int64_t i = 0; i < n; ++i) {
                const double d = m.z[i] - sa * (2.0 * mu[i] - 1.0);
                acc += d * d;
            }
            d2[k] = acc;
        });
        // Responsibilities for a subset of modes (equal priors), by log-sum-exp.
        auto responsibilities = [&](int first, int last) {
            std::vector<double> r(K, 0.0);
            double best = std::numeric_limits<double>::infinity();
            for (int k = first; k < last; ++k) best = std::min(best, d2[k]);
            double sum = 0;
            for (int k = first; k < last; ++k) sum += r[k] = std::exp(-(d2[k] - best) / (2 * s2));
            for (int k = first; k < last; ++k) r[k] /= sum;
            return r;
        };
        auto denoise = [&](const std::vector<double>& r, std::vector<float>& eps) {
            eps.resize(n);
            const double c = sn / s2;
            tbb::parallel_for(
                tbb::blocked_range<int64_t>(0, n, 1 << 14), [&](const tbb::blocked_range<int64_t>& rg) {
                    for (int64_t i = rg.begin(); i < rg.end(); ++i) {
                        double acc = 0;
                        for (int k = 0; k < K; ++k) {
                            if (r[k] != 0)
                                acc += r[k] * (m.z[i] - sa * (2.0 * m.mode_renders[k].rgb[i] - 1.0));
                        }
                        eps[i] = static_cast<float>(c * acc);
                    }
                });
        };
        denoise(responsibilities(0, 1), m.eps_cond);
        denoise(responsibilities(0, K), m.eps_uncond);
        const bool has_negative = K > 1;
        if (has_negative) denoise(responsibilities(1, K), m.eps_neg);
        result->grad_rgb[b].resize(n);
        // x' = 2x − 1: dL/dx = 2 dL/dx'; divided by the batch as DESIGN §6's grad_image is.
        result->loss[b] = CombineSds(m.options.sds, gv.timestep, ab, n, m.eps_cond.data(),
                                     m.eps_uncond.data(), has_negative ? m.eps_neg.data() : nullptr,
                                     m.noise.data(), 2.0 / B, result->grad_rgb[b].data());
        psnr_sum += Psnr(gv.rgb, m.mode_renders[0].rgb.data(), n);
    }
    result->diagnostics["psnr_mode"] = B > 0 ? psnr_sum / B : 0;
}

double Psnr(const float* a, const float* b, int64_t count) {
    double se = 0;
    for (int64_t i = 0; i < count; ++i) {
        const double d = std::clamp(a[i], 0.0f, 1.0f) - std::clamp(b[i], 0.0f, 1.0f);
        se += d * d;
    }
    const double mse = se / std::max<int64_t>(count, 1);
    return mse <= 1e-20 ? 200.0 : -10 * std::log10(mse);
}

}  // namespace gh::refine
