// `--guide photometric`: fit the Gaussians to images from known cameras (3DGS's loss: (1 − λ)·L1 + λ·D-SSIM,
// λ = 0.2), e.g. gsrender's output or photos with a cameras.json. Not a prior: no prompt, no timestep.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "refine/guidance.h"
#include "refine/ssim.h"

namespace gh::refine {

struct PhotometricTargets {
    std::vector<View> views;                 // cameras from cameras.json (focus body)
    std::vector<std::vector<float>> images;  // H×W×3 per camera
};

// Reads DIR/cameras.json and, per camera, the image gsrender would have written for it (splat::ViewStems):
// STEM.exr when present (exact float colours), else STEM.png. Throws InputError naming the file.
PhotometricTargets ReadPhotometricTargets(const std::string& dir);

class PhotometricGuidance : public Guidance {
  public:
    PhotometricGuidance(PhotometricTargets targets, double ssim_weight = 0.2);
    std::string Name() const override { return "photometric"; }
    bool UsesTimesteps() const override { return false; }
    bool ProvidesViews() const override { return true; }
    // `count` distinct target cameras per iteration (all of them when there are fewer).
    std::vector<View> SampleViews(int64_t iteration, int count, std::mt19937_64& rng) override;
    void Evaluate(const GuidanceRequest& request, GuidanceResult* result) override;
    const PhotometricTargets& targets() const { return targets_; }

  private:
    const std::vector<float>& TargetFor(const View* view) const;
    PhotometricTargets targets_;
    double ssim_weight_;
    Ssim ssim_;
    std::vector<float> ssim_grad_;
};

}  // namespace gh::refine
