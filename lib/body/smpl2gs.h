// smpl2gs: pose the body and emit bound Gaussians (the tool's testable entry point; tools/smpl2gs is its
// CLI).
#pragma once

#include <cstdint>
#include <string>

#include "body/body_gaussians.h"

namespace gh::body {

struct Smpl2gsOptions {
    std::string pose_path;             // pose.npz, "-" = stdin, empty = rest pose
    std::string output = "human.ply";  // "-" = stdout
    std::string body_path;             // empty = ResolveBodyModelPath's search
    int64_t index = 0;                 // which pose of N
    bool center = true;                // subtract the posed mesh's mean (seed 000)
    std::string mesh_out;              // optional posed mesh PLY
    BodyGaussianOptions gaussians;

    // Throws UsageError for bad combinations (index < 0, count out of range, both outputs on stdout, …).
    void Check() const;
};

struct Smpl2gsResult {
    int64_t num_gaussians = 0;
    Eigen::Vector3d center = Eigen::Vector3d::Zero();  // what was subtracted from every position
    double seconds_gaussians = 0;                      // time spent building the Gaussians
};

Smpl2gsResult RunSmpl2gs(const Smpl2gsOptions& options);

}  // namespace gh::body
