#include "refine/cameras.h"

#include <algorithm>
#include <cmath>

#include "io/error.h"

namespace gh::refine {
namespace {

constexpr double kPi = 3.14159265358979323846;

// Which focal region each body part belongs to (P order: head, left_arm, right_arm, torso, left_leg,
// right_leg).
constexpr std::array<int, 6> kPartRegion = {int(Focus::kHead), int(Focus::kArms), int(Focus::kArms), -1,
                                            int(Focus::kLegs), int(Focus::kLegs)};

double Uniform(std::mt19937_64& rng, double lo, double hi) {
    if (hi <= lo) return lo;
    return std::uniform_real_distribution<double>(lo, hi)(rng);
}

}  // namespace

const char* FocusName(Focus focus) {
    switch (focus) {
        case Focus::kBody:
            return "body";
        case Focus::kHead:
            return "head";
        case Focus::kArms:
            return "arms";
        case Focus::kLegs:
            return "legs";
    }
    return "?";
}

FocusRegions ComputeFocusRegions(const io::GaussianCloud& cloud) {
    FocusRegions out;
    const int64_t n = cloud.size();
    const bool labelled = static_cast<int64_t>(cloud.binding.part.size()) == n && n > 0;
    std::array<Eigen::Vector3d, 4> lo, hi;
    std::array<int64_t, 4> count{};
    lo.fill(Eigen::Vector3d::Constant(INFINITY));
    hi.fill(Eigen::Vector3d::Constant(-INFINITY));
    for (int64_t i = 0; i < n; ++i) {
        const Eigen::Vector3d p(cloud.means[3 * i], cloud.means[3 * i + 1], cloud.means[3 * i + 2]);
        auto add = [&](int r) {
            lo[r] = lo[r].cwiseMin(p);
            hi[r] = hi[r].cwiseMax(p);
            ++count[r];
        };
        add(0);
        if (labelled && cloud.binding.part[i] < 6 && kPartRegion[cloud.binding.part[i]] >= 0) {
            add(kPartRegion[cloud.binding.part[i]]);
        }
    }
    out.has_parts = labelled && count[1] > 0 && count[2] > 0 && count[3] > 0;
    for (int r = 0; r < 4; ++r) {
        const int src = (count[r] > 0 && (r == 0 || out.has_parts)) ? r : 0;
        if (count[src] == 0) {
            out.centre[r] = Eigen::Vector3d::Zero();
            out.radius[r] = 1.0;
            continue;
        }
        out.centre[r] = 0.5 * (lo[src] + hi[src]);
        out.radius[r] = std::max(1e-3, 0.5 * (hi[src] - lo[src]).norm());
    }
    return out;
}

CameraMode ParseCameraMode(const std::string& name) {
    if (name == "fixed") return CameraMode::kFixed;
    if (name == "random") return CameraMode::kRandom;
    if (name == "hybrid") return CameraMode::kHybrid;
    throw UsageError("--cameras: '" + name + "' is not one of fixed, random, hybrid");
}

void CameraOptions::Check() const {
    auto range = [](double lo, double hi, const char* what, double min, double max) {
        if (!(lo <= hi) || !(lo >= min) || !(hi <= max) || !std::isfinite(lo) || !std::isfinite(hi)) {
            throw UsageError(std::string(what) + ": range must be ordered and within [" +
                             std::to_string(min) + ", " + std::to_string(max) + "]");
        }
    };
    if (size < 8 || size > 4096) throw UsageError("--size must lie in [8, 4096]");
    if (!(fixed_radius > 0) || !(fixed_fov > 0 && fixed_fov < 180)) {
        throw UsageError("fixed cameras need a positive radius and a field of view in (0, 180)");
    }
    range(distance_min, distance_max, "--distance", 1e-3, 1e6);
    if (!(distance_min > 0)) throw UsageError("--distance must be positive");
    range(fov_min, fov_max, "--fov", 1, 179);
    range(elevation_min, elevation_max, "--elevation", -89, 89);
    range(azimuth_min, azimuth_max, "--azimuth", -360, 360);
    double sum = 0;
    for (double p : focus_probability) {
        if (!(p >= 0)) throw UsageError("--focus-probability: probabilities must be non-negative");
        sum += p;
    }
    if (std::abs(sum - 1) > 1e-6) throw UsageError("--focus-probability: probabilities must sum to 1");
    if (!(focal_fill > 0 && focal_fill <= 1)) throw UsageError("focal fill must lie in (0, 1]");
}

CameraSampler::CameraSampler(CameraOptions options, FocusRegions regions)
    : options_(std::move(options)), regions_(std::move(regions)) {
    options_.Check();
}

View CameraSampler::Make(double azimuth, double elevation, double distance, double fov, Focus focus) const {
    View v;
    v.azimuth_deg = azimuth;
    v.elevation_deg = elevation;
    v.distance = distance;
    v.fov_y_deg = fov;
    v.focus = focus;
    v.camera = splat::OrbitCamera(azimuth, elevation, distance, regions_.centre[int(focus)], fov,
                                  options_.size, options_.size);
    return v;
}

std::vector<View> CameraSampler::Sample(int64_t iteration, int count, std::mt19937_64& rng) const {
    std::vector<View> views;
    views.reserve(static_cast<size_t>(count));
    const CameraOptions& o = options_;
    for (int i = 0; i < count; ++i) {
        if (o.mode == CameraMode::kFixed) {
            const int k = static_cast<int>((iteration * count + i) % 8);
            views.push_back(
                Make(45.0 * k, k % 2 == 0 ? 15.0 : -15.0, o.fixed_radius, o.fixed_fov, Focus::kBody));
            continue;
        }
        // Draw order is fixed (focus, azimuth, elevation, distance, fov) so a seed gives the same views.
        Focus focus = Focus::kBody;
        if (o.mode == CameraMode::kHybrid) {
            const double u = Uniform(rng, 0.0, 1.0);
            double acc = 0;
            for (int f = 0; f < 4; ++f) {
                acc += o.focus_probability[f];
                if (u < acc || f == 3) {
                    focus = static_cast<Focus>(f);
                    break;
                }
            }
        }
        const double azimuth = Uniform(rng, o.azimuth_min, o.azimuth_max);
        const double elevation = Uniform(rng, o.elevation_min, o.elevation_max);
        const double distance = Uniform(rng, o.distance_min, o.distance_max);
        double fov = Uniform(rng, o.fov_min, o.fov_max);
        if (focus != Focus::kBody) {
            // Zoom by focal length: the region's bounding sphere fills focal_fill of the image height.
            const double r = regions_.radius[int(focus)];
            fov = std::clamp(2.0 * std::atan(r / (o.focal_fill * distance)) * 180.0 / kPi, 5.0, o.fov_max);
        }
        views.push_back(Make(azimuth, elevation, distance, fov, focus));
    }
    return views;
}

std::vector<View> CameraSampler::Turntable(int count) const {
    std::vector<View> views;
    const bool fixed = options_.mode == CameraMode::kFixed;
    const double distance =
        fixed ? options_.fixed_radius : 0.5 * (options_.distance_min + options_.distance_max);
    const double fov = fixed ? options_.fixed_fov : 0.5 * (options_.fov_min + options_.fov_max);
    for (int i = 0; i < count; ++i)
        views.push_back(Make(360.0 * i / count, 15.0, distance, fov, Focus::kBody));
    return views;
}

}  // namespace gh::refine
