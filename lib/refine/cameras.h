// The cameras a refinement iteration renders: seed 000's fixed ring, threestudio-style random cameras and
// FocalGaussian's hybrid sampling (seed 001: full body, head, arms or legs with probability 0.25 each, the
// local cameras aimed at the part's centre and zoomed in). Conventions: DESIGN.md §3 (splat::OrbitCamera).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "io/gaussian_ply.h"
#include "splat/camera.h"

namespace gh::refine {

// What a view looks at; the focal prompt prefix follows it (prompts.h).
enum class Focus { kBody = 0, kHead = 1, kArms = 2, kLegs = 3 };
const char* FocusName(Focus focus);

struct View {
    splat::Camera camera;
    double azimuth_deg = 0;  // DESIGN §3: 0 = front, positive toward the body's left
    double elevation_deg = 0;
    double distance = 0;
    double fov_y_deg = 0;
    Focus focus = Focus::kBody;
};

// Centres and radii of the body and its focal regions, from the Gaussians' part labels (binding `part`);
// without labels every region is the whole body.
struct FocusRegions {
    std::array<Eigen::Vector3d, 4> centre;
    std::array<double, 4> radius{};  // bounding-sphere radius about the centre
    bool has_parts = false;
};
FocusRegions ComputeFocusRegions(const io::GaussianCloud& cloud);

enum class CameraMode { kFixed, kRandom, kHybrid };
CameraMode ParseCameraMode(const std::string& name);  // "fixed", "random", "hybrid"; UsageError otherwise

struct CameraOptions {
    CameraMode mode = CameraMode::kHybrid;
    int size = 512;  // square renders
    // kFixed: seed 000's 8 cameras on a sphere of radius 3 (azimuths every 45°, elevations alternating
    // +15° / −15°), fixed_fov vertical field of view.
    double fixed_radius = 3.0, fixed_fov = 40.0;
    // kRandom / kHybrid: FocalGaussian's ranges (seed 001).
    double distance_min = 1.5, distance_max = 2.0;
    double fov_min = 40, fov_max = 70;
    double elevation_min = -30, elevation_max = 30;
    double azimuth_min = -180, azimuth_max = 180;
    // kHybrid: probability of each focus, body / head / arms / legs.
    std::array<double, 4> focus_probability = {0.25, 0.25, 0.25, 0.25};
    // Local cameras zoom so the region's bounding sphere spans this fraction of the image height.
    double focal_fill = 0.9;

    void Check() const;  // UsageError for empty or inverted ranges, probabilities that do not sum to 1
};

class CameraSampler {
  public:
    CameraSampler(CameraOptions options, FocusRegions regions);
    // The views of one iteration. kFixed returns `count` of the 8 fixed cameras in turn (a rotating window
    // starting at iteration·count mod 8), so every camera is seen equally often.
    std::vector<View> Sample(int64_t iteration, int count, std::mt19937_64& rng) const;
    // Evaluation views: `count` azimuths evenly over 360° at elevation 15°, whole body, at the middle
    // distance and FOV of the random range (or the fixed ring's radius and FOV for kFixed).
    std::vector<View> Turntable(int count) const;
    const CameraOptions& options() const { return options_; }

  private:
    View Make(double azimuth, double elevation, double distance, double fov, Focus focus) const;
    CameraOptions options_;
    FocusRegions regions_;
};

}  // namespace gh::refine
