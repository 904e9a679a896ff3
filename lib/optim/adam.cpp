#include "optim/adam.h"

#include <tbb/parallel_for.h>

#include <cmath>

#include "io/error.h"

namespace gh::optim {

Adam::Adam(AdamOptions options) : options_(options) {
    if (!(options.beta1 >= 0 && options.beta1 < 1) || !(options.beta2 >= 0 && options.beta2 < 1) ||
        !(options.epsilon > 0)) {
        throw Error("Adam: betas must lie in [0, 1) and epsilon be positive");
    }
}

int Adam::AddGroup(std::string name, int64_t rows, int row_size, double learning_rate) {
    if (rows < 0 || row_size <= 0) throw Error("Adam: group '" + name + "' has a bad size");
    if (!(learning_rate >= 0) || !std::isfinite(learning_rate)) {
        throw Error("Adam: group '" + name + "' needs a finite, non-negative learning rate");
    }
    Group g;
    g.name = std::move(name);
    g.rows = rows;
    g.row_size = row_size;
    g.lr = learning_rate;
    g.m.assign(static_cast<size_t>(rows * row_size), 0.0f);
    g.v.assign(static_cast<size_t>(rows * row_size), 0.0f);
    groups_.push_back(std::move(g));
    return static_cast<int>(groups_.size()) - 1;
}

void Adam::SetLearningRate(int group, double learning_rate) {
    if (!(learning_rate >= 0) || !std::isfinite(learning_rate)) {
        throw Error("Adam: group '" + groups_[group].name + "' needs a finite, non-negative learning rate");
    }
    groups_[group].lr = learning_rate;
}

void Adam::SetColumnScale(int group, std::vector<float> scale) {
    Group& g = groups_[group];
    if (static_cast<int>(scale.size()) != g.row_size) {
        throw Error("Adam: column scale of group '" + g.name + "' needs " + std::to_string(g.row_size) +
                    " values");
    }
    for (float v : scale) {
        if (!(v >= 0) || !std::isfinite(v))
            throw Error("Adam: column scales must be finite and non-negative");
    }
    g.column_scale = std::move(scale);
}

void Adam::Step(const std::vector<float*>& params, const std::vector<const float*>& grads) {
    if (params.size() != groups_.size() || grads.size() != groups_.size()) {
        throw Error("Adam: step needs one parameter and one gradient array per group");
    }
    ++step_;
    const double b1 = options_.beta1, b2 = options_.beta2;
    const double c1 = 1.0 - std::pow(b1, static_cast<double>(step_));
    const double c2 = 1.0 - std::pow(b2, static_cast<double>(step_));
    for (size_t gi = 0; gi < groups_.size(); ++gi) {
        Group& g = groups_[gi];
        if (g.lr == 0 || g.rows == 0) continue;
        float* p = params[gi];
        const float* dp = grads[gi];
        float* m = g.m.data();
        float* v = g.v.data();
        // Bias corrections folded into the step size and ε, as in the paper's Algorithm 1 (final lines).
        const float step = static_cast<float>(g.lr * std::sqrt(c2) / c1);
        const float eps = static_cast<float>(options_.epsilon * std::sqrt(c2));
        const float fb1 = static_cast<float>(b1), fb2 = static_cast<float>(b2);
        const int64_t n = g.rows * g.row_size;
        const float* cs = g.column_scale.empty() ? nullptr : g.column_scale.data();
        const int rs = g.row_size;
        tbb::parallel_for(tbb::blocked_range<int64_t>(0, n, 16384),
                          [&](const tbb::blocked_range<int64_t>& r) {
                              for (int64_t i = r.begin(); i < r.end(); ++i) {
                                  const float gr = dp[i];
                                  m[i] = fb1 * m[i] + (1.0f - fb1) * gr;
                                  v[i] = fb2 * v[i] + (1.0f - fb2) * gr * gr;
                                  const float s = cs ? step * cs[i % rs] : step;
                                  p[i] -= s * m[i] / (std::sqrt(v[i]) + eps);
                              }
                          });
    }
}

void Adam::Reindex(const std::vector<uint8_t>& keep, int64_t appended) {
    for (Group& g : groups_) {
        if (static_cast<int64_t>(keep.size()) != g.rows) {
            throw Error("Adam: reindex of group '" + g.name + "' with " + std::to_string(keep.size()) +
                        " flags for " + std::to_string(g.rows) + " rows");
        }
        int64_t out = 0;
        for (int64_t r = 0; r < g.rows; ++r) {
            if (!keep[r]) continue;
            for (int k = 0; k < g.row_size; ++k) {
                g.m[out * g.row_size + k] = g.m[r * g.row_size + k];
                g.v[out * g.row_size + k] = g.v[r * g.row_size + k];
            }
            ++out;
        }
        g.rows = out + appended;
        g.m.resize(static_cast<size_t>(g.rows * g.row_size));
        g.v.resize(static_cast<size_t>(g.rows * g.row_size));
        std::fill(g.m.begin() + out * g.row_size, g.m.end(), 0.0f);
        std::fill(g.v.begin() + out * g.row_size, g.v.end(), 0.0f);
    }
}

}  // namespace gh::optim
