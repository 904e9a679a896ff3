#include "refine/photometric_guidance.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>

#include "io/error.h"
#include "io/image.h"
#include "splat/gsrender.h"

namespace gh::refine {

PhotometricTargets ReadPhotometricTargets(const std::string& dir) {
    namespace fs = std::filesystem;
    const std::string cameras_path = (fs::path(dir) / "cameras.json").string();
    PhotometricTargets t;
    const std::vector<splat::Camera> cameras = splat::ReadCamerasJson(cameras_path);
    if (cameras.empty()) throw InputError(cameras_path, "cameras", "is empty");
    const std::vector<std::string> stems = splat::ViewStems(cameras);
    for (size_t i = 0; i < cameras.size(); ++i) {
        std::string path = (fs::path(dir) / (stems[i] + ".exr")).string();
        std::error_code ec;
        if (!fs::exists(path, ec)) path = (fs::path(dir) / (stems[i] + ".png")).string();
        io::RgbImage img = io::ReadRgbImage(path);
        if (img.width != cameras[i].width || img.height != cameras[i].height) {
            throw InputError(path, "",
                             "is " + std::to_string(img.width) + "×" + std::to_string(img.height) +
                                 " but cameras.json says " + std::to_string(cameras[i].width) + "×" +
                                 std::to_string(cameras[i].height));
        }
        for (float v : img.rgb) {
            if (!std::isfinite(v)) throw InputError(path, "", "has non-finite pixel values");
        }
        View v;
        v.camera = cameras[i];
        t.views.push_back(v);
        t.images.push_back(std::move(img.rgb));
    }
    return t;
}

PhotometricGuidance::PhotometricGuidance(PhotometricTargets targets, double ssim_weight)
    : targets_(std::move(targets)), ssim_weight_(ssim_weight) {
    if (targets_.views.empty()) throw UsageError("--guide photometric needs target images");
    if (!(ssim_weight >= 0 && ssim_weight <= 1)) throw UsageError("--ssim-weight must lie in [0, 1]");
}

std::vector<View> PhotometricGuidance::SampleViews(int64_t /*iteration*/, int count, std::mt19937_64& rng) {
    std::vector<size_t> order(targets_.views.size());
    std::iota(order.begin(), order.end(), size_t{0});
    // A partial Fisher–Yates shuffle drawn from the loop's generator (reproducible per seed).
    const size_t k = std::min(order.size(), static_cast<size_t>(count));
    for (size_t i = 0; i < k; ++i) {
        const size_t j = i + static_cast<size_t>(rng() % (order.size() - i));
        std::swap(order[i], order[j]);
    }
    std::vector<View> out;
    for (size_t i = 0; i < k; ++i) out.push_back(targets_.views[order[i]]);
    return out;
}

const std::vector<float>& PhotometricGuidance::TargetFor(const View* view) const {
    for (size_t i = 0; i < targets_.views.size(); ++i) {
        if (targets_.views[i].camera.world_to_camera == view->camera.world_to_camera &&
            targets_.views[i].camera.fx == view->camera.fx &&
            targets_.views[i].camera.width == view->camera.width) {
            return targets_.images[i];
        }
    }
    throw Error("photometric guidance: a view that is not one of the target cameras");
}

void PhotometricGuidance::Evaluate(const GuidanceRequest& request, GuidanceResult* result) {
    const int B = static_cast<int>(request.views.size());
    result->grad_rgb.resize(B);
    result->grad_depth.clear();
    result->loss.assign(B, 0.0);
    double l1_sum = 0, ssim_sum = 0;
    for (int b = 0; b < B; ++b) {
        const GuidanceView& gv = request.views[b];
        const int w = gv.view->camera.width, h = gv.view->camera.height;
        const int64_t n = int64_t{w} * h * 3;
        const std::vector<float>& target = TargetFor(gv.view);
        std::vector<float>& grad = result->grad_rgb[b];
        grad.resize(n);
        ssim_grad_.resize(n);
        const double ssim =
            ssim_weight_ > 0 ? ssim_.Evaluate(gv.rgb, target.data(), w, h, 3, ssim_grad_.data()) : 1;
        double l1 = 0;
        const double l1_scale = (1 - ssim_weight_) / double(n) / B, ssim_scale = ssim_weight_ / B;
        for (int64_t i = 0; i < n; ++i) {
            const double d = gv.rgb[i] - target[i];
            l1 += std::abs(d);
            // L = (1 − λ) mean|x − y| + λ (1 − SSIM), per view, averaged over the batch.
            grad[i] = static_cast<float>(l1_scale * (d > 0   ? 1
                                                     : d < 0 ? -1
                                                             : 0) -
                                         (ssim_weight_ > 0 ? ssim_scale * ssim_grad_[i] : 0.0));
        }
        l1 /= double(n);
        result->loss[b] = (1 - ssim_weight_) * l1 + ssim_weight_ * (1 - ssim);
        l1_sum += l1;
        ssim_sum += ssim;
    }
    result->diagnostics["l1"] = B ? l1_sum / B : 0;
    result->diagnostics["ssim"] = B ? ssim_sum / B : 0;
}

}  // namespace gh::refine
