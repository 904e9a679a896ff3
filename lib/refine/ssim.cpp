#include "refine/ssim.h"

#include <array>
#include <cmath>

namespace gh::refine {
namespace {

constexpr int kRadius = 5;  // 11 taps
constexpr double kC1 = 0.01 * 0.01, kC2 = 0.03 * 0.03;

std::array<double, 2 * kRadius + 1> Window() {
    std::array<double, 2 * kRadius + 1> g{};
    double sum = 0;
    for (int i = -kRadius; i <= kRadius; ++i) sum += g[i + kRadius] = std::exp(-(i * i) / (2 * 1.5 * 1.5));
    for (double& v : g) v /= sum;
    return g;
}

}  // namespace

// Separable "same" filtering with zero padding. The window is symmetric, so this is also the adjoint of
// itself: the gradient reuses it.
void Ssim::Filter(const std::vector<double>& in, std::vector<double>& out) {
    static const auto g = Window();
    tmp_.assign(in.size(), 0.0);
    out.assign(in.size(), 0.0);
    for (int y = 0; y < h_; ++y) {
        const double* row = &in[size_t(y) * w_];
        double* t = &tmp_[size_t(y) * w_];
        for (int x = 0; x < w_; ++x) {
            double acc = 0;
            for (int k = -kRadius; k <= kRadius; ++k) {
                const int xx = x + k;
                if (xx >= 0 && xx < w_) acc += g[k + kRadius] * row[xx];
            }
            t[x] = acc;
        }
    }
    for (int y = 0; y < h_; ++y) {
        double* o = &out[size_t(y) * w_];
        for (int k = -kRadius; k <= kRadius; ++k) {
            const int yy = y + k;
            if (yy < 0 || yy >= h_) continue;
            const double gk = g[k + kRadius];
            const double* t = &tmp_[size_t(yy) * w_];
            for (int x = 0; x < w_; ++x) o[x] += gk * t[x];
        }
    }
}

double Ssim::Evaluate(const float* x, const float* y, int width, int height, int channels, float* grad_x) {
    w_ = width;
    h_ = height;
    const size_t n = size_t(width) * height;
    const double norm = 1.0 / (double(n) * channels);
    double total = 0;
    plane_x_.resize(n);
    plane_y_.resize(n);
    work_.resize(n);
    for (int c = 0; c < channels; ++c) {
        for (size_t i = 0; i < n; ++i) {
            plane_x_[i] = x[i * channels + c];
            plane_y_[i] = y[i * channels + c];
        }
        Filter(plane_x_, mx_);
        Filter(plane_y_, my_);
        for (size_t i = 0; i < n; ++i) work_[i] = plane_x_[i] * plane_x_[i];
        Filter(work_, exx_);
        for (size_t i = 0; i < n; ++i) work_[i] = plane_y_[i] * plane_y_[i];
        Filter(work_, eyy_);
        for (size_t i = 0; i < n; ++i) work_[i] = plane_x_[i] * plane_y_[i];
        Filter(work_, exy_);
        if (grad_x) {
            a_.resize(n);
            b_.resize(n);
            c_.resize(n);
        }
        for (size_t i = 0; i < n; ++i) {
            const double mx = mx_[i], my = my_[i];
            const double sxx = exx_[i] - mx * mx, syy = eyy_[i] - my * my, sxy = exy_[i] - mx * my;
            const double A1 = 2 * mx * my + kC1, A2 = 2 * sxy + kC2;
            const double B1 = mx * mx + my * my + kC1, B2 = sxx + syy + kC2;
            const double s = A1 * A2 / (B1 * B2);
            total += s;
            if (grad_x) {
                // S as a function of the filtered μx, E[x²], E[xy] (σx² = E[x²] − μx², σxy = E[xy] − μx μy).
                a_[i] = (2 * my * A2 - 2 * my * A1) / (B1 * B2) - s * (2 * mx / B1 - 2 * mx / B2);  // ∂S/∂μx
                b_[i] = -s / B2;             // ∂S/∂E[x²]
                c_[i] = 2 * A1 / (B1 * B2);  // ∂S/∂E[xy]
            }
        }
        if (grad_x) {
            Filter(a_, fa_);
            Filter(b_, fb_);
            Filter(c_, fc_);
            for (size_t i = 0; i < n; ++i) {
                grad_x[i * channels + c] =
                    static_cast<float>(norm * (fa_[i] + 2 * plane_x_[i] * fb_[i] + plane_y_[i] * fc_[i]));
            }
        }
    }
    return total * norm;
}

}  // namespace gh::refine
