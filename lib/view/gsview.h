// gsview: look at a Gaussian PLY (optionally animated) in a window, or render the same view headless through
// OSMesa (the tool's testable entry point; tools/gsview is its CLI; docs/tools/gsview.md). Both paths draw
// the CPU rasteriser's image (splat::Render, as gsrender) as a texture with OpenGL (view/frame_renderer.h).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "view/frame_renderer.h"
#include "view/scene.h"

namespace gh::view {

struct GsviewOptions {
    SceneOptions scene;  // the PLY and its animation

    bool headless = false;  // OSMesa, no window
    std::string output;     // --headless: the PNG written
    int width = 1024, height = 1024;

    // The orbit camera as gsrender's (DESIGN.md §3): azimuth 0 in front (+Z), positive toward the body's
    // left (+X), elevation positive above, looking at the bounding-box centre of the first animation frame.
    double azimuth = 0, elevation = 15, radius = 4, fov = 40;
    bool has_look_at = false;
    Eigen::Vector3d look_at = Eigen::Vector3d::Zero();
    Eigen::Vector3d background = Eigen::Vector3d::Zero();

    bool show_mesh = false;     // start with the body mesh overlay (key M)
    bool part_colours = false;  // start in part colours (key P)
    bool paused = false;        // start with the animation paused (key space)
    int64_t frame = 0;          // the animation frame shown first (headless: the one rendered)

    int benchmark = 0;  // > 0: draw this many frames of a camera turning 360°, print the frame rate, exit
    std::string screenshot;  // window: write the window's front buffer as PNG after exit_after frames
    int exit_after = 0;      // window: close after this many frames (0: when the user closes it)

    void Check() const;  // throws UsageError
};

struct GsviewResult {
    int64_t frames = 0;  // frames drawn
    double seconds = 0;  // wall time of those frames (benchmark)
    FrameTiming mean;    // per frame
};

GsviewResult RunGsview(const GsviewOptions& options);

}  // namespace gh::view
