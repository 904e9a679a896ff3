// gsrender: render a Gaussian PLY from orbit cameras or a cameras.json (the tool's testable entry point;
// tools/gsrender is its CLI). Interface and outputs: DESIGN.md §6, docs/tools/gsrender.md.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "io/image.h"
#include "splat/camera.h"

namespace gh::splat {

struct GsrenderOptions {
    std::string input;       // Gaussian PLY, "-" = stdin
    std::string output_dir;  // created if missing (with its parents)

    // Orbit cameras (used when cameras_path is empty), DESIGN.md §3.
    int orbit = 8;             // views, azimuths evenly over 360° from 0° (front)
    double elevation = 15;     // degrees, in [-90, 90]
    double radius = 4;         // distance to the look-at point
    double fov = 40;           // vertical field of view, degrees, in (0, 180)
    bool has_look_at = false;  // false: the centre of the Gaussians' bounding box
    Eigen::Vector3d look_at = Eigen::Vector3d::Zero();
    int width = 512, height = 512;

    std::string cameras_path;  // cameras.json; replaces every orbit option above

    Eigen::Vector3d background = Eigen::Vector3d::Zero();  // in [0, 1], same space as the Gaussians' colours
    bool antialiased = false;
    int sh_degree = -1;  // −1: the file's degree
    // PNG / MP4 encoding of the rendered colours. kLinear writes the rasteriser's values as they are (3DGS
    // colours are display-encoded, as INRIA and gsplat save them); kSrgb treats them as linear light.
    io::Transfer transfer = io::Transfer::kLinear;
    bool write_png = true;  // NNNN.png and NNNN_alpha.png
    bool write_exr = true;  // NNNN.exr and NNNN_depth.exr

    std::string video;  // optional turntable MP4 of the views in order
    double fps = 30;

    // Throws UsageError for bad values and combinations.
    void Check() const;
};

struct GsrenderResult {
    std::vector<Camera> cameras;  // as written to cameras.json (names = the file stems)
    int64_t num_gaussians = 0;
    Eigen::Vector3d look_at = Eigen::Vector3d::Zero();  // orbit mode
};

// Renders every view and publishes the outputs all at once: a failure leaves no new files behind.
GsrenderResult RunGsrender(const GsrenderOptions& options);

// The file stems for the views: the camera names when every one is a safe, distinct file name
// ([A-Za-z0-9._-], at most 100 characters, not starting with '.', no clash between any output files),
// otherwise the indices "0000", "0001", ….
std::vector<std::string> ViewStems(const std::vector<Camera>& cameras);

}  // namespace gh::splat
