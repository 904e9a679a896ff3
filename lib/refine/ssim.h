// SSIM (Wang et al. 2004) as 3DGS trains with it: an 11×11 Gaussian window (σ = 1.5), zero padding so the map
// has the image's size, C1 = 0.01², C2 = 0.03², the mean over every pixel and channel; and its exact
// gradient.
#pragma once

#include <vector>

namespace gh::refine {

class Ssim {
  public:
    // Returns mean SSIM(x, y) for H×W×C interleaved images. When `grad_x` is not null it receives
    // d(mean SSIM)/dx (H×W×C). Buffers are kept between calls.
    double Evaluate(const float* x, const float* y, int width, int height, int channels, float* grad_x);

  private:
    void Filter(const std::vector<double>& in, std::vector<double>& out);
    int w_ = 0, h_ = 0;
    std::vector<double> mx_, my_, exx_, eyy_, exy_, tmp_, a_, b_, c_, fa_, fb_, fc_, plane_x_, plane_y_,
        work_;
};

}  // namespace gh::refine
