// Any triangle mesh → 3D Gaussians on its surface, coloured from the mesh: the body's area-uniform surface
// sampling and 3DGS initialisation (body_gaussians.h) on plain vertices and faces, without a binding.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>

#include "body/mesh_io.h"
#include "io/gaussian_ply.h"

namespace gh::body {

// Where the Gaussians' colours come from: per-vertex colours interpolated barycentrically, else per-face
// colours, else a constant.
enum class MeshColorSource { kVertex, kFace, kConstant };

struct MeshGaussianOptions {
    int64_t count = 0;  // 0: DefaultMeshGaussianCount(area)
    int sh_degree = 0;
    double opacity =
        0.9;  // initial opacity (stored as a logit); high, since objects are rendered as they are
    double flatness = 0.1;  // scale along the normal relative to the in-plane scale
    Eigen::Vector3d color = Eigen::Vector3d::Constant(0.6);  // for meshes without colours, RGB in [0, 1]
    int knn = 3;
    uint64_t seed = 0;
};

// The default sample count: 50,000 per square metre of surface, clamped to [1,000, 20,000] (a 0.9 m sword
// gets about 5,000, a 0.22 m ball about 7,600; a large or non-metric mesh stops at 20,000).
constexpr double kMeshGaussiansPerSquareMetre = 50000;
constexpr int64_t kMeshGaussiansMin = 1000, kMeshGaussiansMax = 20000;
int64_t DefaultMeshGaussianCount(double area);

double MeshArea(const TriangleMesh& mesh);
MeshColorSource ColorSourceOf(const TriangleMesh& mesh);
// The mesh's colour at barycentrics w (of face f's corners): Σ w_k · vertex colour, else the face colour,
// else `fallback`.
Eigen::Vector3d MeshColorAt(const TriangleMesh& mesh, int64_t face, const Eigen::Vector3d& w,
                            const Eigen::Vector3d& fallback);

// Samples the Gaussians on `mesh` (positions as given: no centring). `source` names the mesh in errors
// (InputError: no faces, zero area). Bit-reproducible per seed.
io::GaussianCloud MeshToGaussians(const TriangleMesh& mesh, const MeshGaussianOptions& options,
                                  const std::string& source);

}  // namespace gh::body
