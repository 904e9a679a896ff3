// mesh2gs: any mesh OpenMesh reads → surface Gaussians coloured from the mesh (the tool's testable entry
// point; tools/mesh2gs is its CLI).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "body/mesh_gaussians.h"

namespace gh::body {

struct Mesh2gsOptions {
    std::string mesh_path;              // .obj, .ply, .off or .stl
    std::string output = "object.ply";  // "-" = stdout
    bool center = true;                 // subtract the mesh's bounding-box centre (what animate places)
    double scale = 1.0;                 // positions × scale after centring (e.g. 0.001 for a mesh in mm)
    MeshGaussianOptions gaussians;

    // Throws UsageError for bad values (count < 0, opacity outside (0,1), colour outside [0,1], …).
    void Check() const;
};

struct Mesh2gsResult {
    int64_t num_gaussians = 0;
    Eigen::Vector3d center = Eigen::Vector3d::Zero();  // what was subtracted (before scaling)
    MeshColorSource colors = MeshColorSource::kConstant;
    double area = 0;  // of the scaled mesh, square metres (if the mesh is in metres)
};

Mesh2gsResult RunMesh2gs(const Mesh2gsOptions& options);

}  // namespace gh::body
