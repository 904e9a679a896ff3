// Adam (Kingma & Ba 2015) over named parameter groups with their own learning rates, as 3DGS and
// threestudio optimise Gaussians: one group per attribute (means, scales, rotations, colours, opacities).
// Groups can grow and shrink with densification: moments follow the parameters' rows.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace gh::optim {

struct AdamOptions {
    double beta1 = 0.9;
    double beta2 = 0.99;     // FocalGaussian's β = (0.9, 0.99)
    double epsilon = 1e-15;  // as 3DGS (Gaussian parameters have tiny gradients)
};

class Adam {
  public:
    explicit Adam(AdamOptions options = {});

    // Registers a group of `rows` × `row_size` values. Returns its index. Learning rate 0 freezes the group
    // (its moments stay zero and its values are never touched).
    int AddGroup(std::string name, int64_t rows, int row_size, double learning_rate);
    void SetLearningRate(int group, double learning_rate);
    // Per-column multipliers of the learning rate within a row (size row_size): 3DGS steps the higher SH
    // coefficients at 1/20 of the DC term's rate within one colour array.
    void SetColumnScale(int group, std::vector<float> scale);
    double LearningRate(int group) const { return groups_[group].lr; }
    const std::string& Name(int group) const { return groups_[group].name; }
    int num_groups() const { return static_cast<int>(groups_.size()); }

    // One step on every group: params[g] -= lr·m̂/(√v̂ + ε) with bias correction. `params[g]` and `grads[g]`
    // hold rows × row_size values. Non-finite gradients are an error (the caller checks and names them).
    void Step(const std::vector<float*>& params, const std::vector<const float*>& grads);
    int64_t steps() const { return step_; }

    // Densification: keep the rows where keep[i] (moments move with them), then append `appended` rows with
    // zero moments, in every group (3DGS also starts new Gaussians with fresh moments).
    void Reindex(const std::vector<uint8_t>& keep, int64_t appended);
    // The moments, for checkpoints (--resume restores them).
    std::vector<float>& FirstMoment(int group) { return groups_[group].m; }
    std::vector<float>& SecondMoment(int group) { return groups_[group].v; }
    int64_t rows(int group) const { return groups_[group].rows; }
    void SetSteps(int64_t steps) { step_ = steps; }

  private:
    struct Group {
        std::string name;
        int64_t rows = 0;
        int row_size = 0;
        double lr = 0;
        std::vector<float> m, v;
        std::vector<float> column_scale;  // empty = 1
    };
    AdamOptions options_;
    std::vector<Group> groups_;
    int64_t step_ = 0;
};

}  // namespace gh::optim
