#include "refine/guidance.h"

#include <algorithm>
#include <cmath>

#include "io/error.h"

namespace gh::refine {
namespace {

// A uniform double in (0, 1): 53 random bits, never 0 (log(0) in Box–Muller).
double OpenUnit(uint64_t& state) { return (static_cast<double>(SplitMix64(state) >> 11) + 0.5) * 0x1.0p-53; }

}  // namespace

uint64_t SplitMix64(uint64_t& state) {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

SdsMode ParseSdsMode(const std::string& name) {
    if (name == "sds") return SdsMode::kSds;
    if (name == "nfsd") return SdsMode::kNfsd;
    throw UsageError("--mode: '" + name + "' is not one of sds, nfsd");
}

SdsWeighting ParseSdsWeighting(const std::string& name) {
    if (name == "sds") return SdsWeighting::kSds;
    if (name == "uniform") return SdsWeighting::kUniform;
    if (name == "fantasia3d") return SdsWeighting::kFantasia3d;
    throw UsageError("--weighting: '" + name + "' is not one of sds, uniform, fantasia3d");
}

const char* SdsModeName(SdsMode mode) { return mode == SdsMode::kSds ? "sds" : "nfsd"; }

const char* SdsWeightingName(SdsWeighting weighting) {
    switch (weighting) {
        case SdsWeighting::kSds:
            return "sds";
        case SdsWeighting::kUniform:
            return "uniform";
        case SdsWeighting::kFantasia3d:
            return "fantasia3d";
    }
    return "?";
}

NoiseSchedule::NoiseSchedule(int num_train_timesteps, double beta_start, double beta_end) {
    if (num_train_timesteps < 2) throw Error("noise schedule: needs at least 2 timesteps");
    alphas_cumprod_.resize(static_cast<size_t>(num_train_timesteps));
    const double a = std::sqrt(beta_start), b = std::sqrt(beta_end);
    double prod = 1;
    for (int t = 0; t < num_train_timesteps; ++t) {
        const double s = a + (b - a) * t / (num_train_timesteps - 1);
        prod *= 1 - s * s;
        alphas_cumprod_[static_cast<size_t>(t)] = prod;
    }
}

double SdsWeight(SdsWeighting weighting, double alpha_bar) {
    switch (weighting) {
        case SdsWeighting::kSds:
            return 1 - alpha_bar;
        case SdsWeighting::kUniform:
            return 1;
        case SdsWeighting::kFantasia3d:
            return std::sqrt(alpha_bar) * (1 - alpha_bar);
    }
    return 1;
}

void SeededNoise(uint64_t seed, int64_t count, std::vector<float>* out) {
    out->resize(static_cast<size_t>(count));
    uint64_t state = seed;
    for (int64_t i = 0; i < count; i += 2) {
        const double r = std::sqrt(-2 * std::log(OpenUnit(state)));
        const double phi = 2 * 3.14159265358979323846 * OpenUnit(state);
        (*out)[static_cast<size_t>(i)] = static_cast<float>(r * std::cos(phi));
        if (i + 1 < count) (*out)[static_cast<size_t>(i + 1)] = static_cast<float>(r * std::sin(phi));
    }
}

double CombineSds(const SdsOptions& o, int t, double alpha_bar, int64_t count, const float* eps_cond,
                  const float* eps_uncond, const float* eps_neg, const float* noise, double scale,
                  float* grad) {
    const double w = SdsWeight(o.weighting, alpha_bar) * scale;
    const double s = o.guidance_scale;
    const bool negative = o.mode == SdsMode::kNfsd && t >= o.nfsd_t_gate && eps_neg != nullptr;
    const double clip = o.grad_clip;
    double loss = 0;
    for (int64_t i = 0; i < count; ++i) {
        double g;
        if (o.mode == SdsMode::kSds) {
            g = eps_uncond[i] + s * (eps_cond[i] - eps_uncond[i]) - noise[i];
        } else {
            const double delta_d = eps_uncond[i] - (negative ? eps_neg[i] : 0.0);
            g = delta_d + s * (eps_cond[i] - eps_uncond[i]);
        }
        g *= w;
        if (!std::isfinite(g)) g = 0;
        if (clip > 0) g = std::clamp(g, -clip, clip);
        grad[i] = static_cast<float>(g);
        loss += 0.5 * g * g;
    }
    return loss;
}

}  // namespace gh::refine
