// `--guide analytic`: score distillation against a prior whose score is known in closed form, so the whole
// SDS path (noising, classifier-free guidance, w(t), NFSD) can be checked without diffusion weights (DESIGN
// §4: "SDS with it must converge to a mixture mode").
//
// The prior over a view's image is a Gaussian mixture Σ_k π_k N(μ_k, σ² I) in the denoiser's space
// x' = 2x − 1, whose modes μ_k are the reference Gaussian sets rendered from that view's camera. Noised,
// z_t = √ᾱ x' + √(1−ᾱ) ε has the mixture density Σ_k π_k N(√ᾱ μ_k, s² I), s² = ᾱσ² + 1 − ᾱ, and the ideal
// denoiser is ε̂(z_t) = −√(1−ᾱ) ∇ log p_t(z_t) = √(1−ᾱ)/s² · Σ_k r_k(z_t) (z_t − √ᾱ μ_k), with r the posterior
// responsibilities. The conditional prior ("the prompt") is mode 0 alone; the unconditional one is every
// mode; the negative one is every mode but 0.
#pragma once

#include <memory>
#include <vector>

#include "io/gaussian_ply.h"
#include "refine/guidance.h"

namespace gh::refine {

struct AnalyticOptions {
    std::vector<io::GaussianCloud> references;  // [0]: the conditional mode; at least one
    bool grey_mode = true;  // also a mode: reference 0's geometry in uniform grey (unconditional only)
    double sigma = 0.02;    // component standard deviation in x' units
    SdsOptions sds;
    splat::RenderOptions render;  // how the modes are rendered (background as the loop's)
};

class AnalyticGuidance : public Guidance {
  public:
    explicit AnalyticGuidance(AnalyticOptions options);
    ~AnalyticGuidance() override;
    std::string Name() const override { return "analytic"; }
    void Evaluate(const GuidanceRequest& request, GuidanceResult* result) override;

    // The conditional mode seen from `camera` (what SDS should converge to): reference 0's render.
    std::vector<float> Mode(const splat::Camera& camera) const;
    int num_modes() const;

  private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

// Peak signal-to-noise ratio of `a` against `b` for values in [0, 1] (both clamped), in dB.
double Psnr(const float* a, const float* b, int64_t count);

}  // namespace gh::refine
