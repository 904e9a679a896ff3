// A posed body mesh → 3D Gaussians bound to it (seed 000: one per vertex; seed 001 FocalGaussian: uniform
// area-weighted surface samples). The binding (face, barycentrics, offset along the normal, part) lets later
// stages re-pose the Gaussians with the body.
#pragma once

#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "body/body_model.h"
#include "io/gaussian_ply.h"

namespace gh::body {

enum class GaussianMode { kVertex, kSurface };
enum class ColorScheme { kRandom, kGray, kSkin, kParts };

struct BodyGaussianOptions {
    GaussianMode mode = GaussianMode::kVertex;
    int64_t count = 100000;  // surface mode only
    ColorScheme color = ColorScheme::kRandom;
    int sh_degree = 0;
    double opacity = 0.1;   // initial opacity (stored as a logit)
    double flatness = 0.1;  // scale along the normal relative to the in-plane scale
    int knn = 3;            // neighbours averaged for the initial scale (3DGS uses 3)
    uint64_t seed = 0;
};

// The colour each part gets with ColorScheme::kParts (left parts cool, right parts warm).
Eigen::Vector3d PartColor(int part);

// Area-uniform samples on a triangle mesh (seed 001's surface sampling): a face by inverse CDF over the face
// areas, barycentrics by the square-root warp, two draws of `rng` then one, in that order per sample. Each
// sample keeps its face, barycentrics (w0, w1, w2) of the face's corners, point, unit face normal (+Y for a
// degenerate face) and tangent (b − a). Throws InputError(source, field) when there is no face or no area.
struct SurfaceSamples {
    std::vector<int32_t> face;
    std::vector<Eigen::Vector3d> weights;
    RowMatrixX3d points;
    std::vector<Eigen::Vector3d> normals, tangents;
};
SurfaceSamples SampleSurface(const RowMatrixX3d& vertices, const RowMatrixX3i& faces, int64_t count,
                             std::mt19937_64& rng, const std::string& source, const std::string& field);

// The 3DGS initialisation on given points: colour `rgb` as the SH DC term ((c − 0.5)/C0, higher bands zero),
// `opacity` as a logit, scale NearestNeighbourSpacing(k = knn) in the plane and × `flatness` along the
// normal, rotation with z along the normal and x along the tangent. No binding.
io::GaussianCloud SurfaceGaussians(const RowMatrixX3d& centers, const std::vector<Eigen::Vector3d>& normals,
                                   const std::vector<Eigen::Vector3d>& tangents,
                                   const std::vector<Eigen::Vector3d>& rgb, int sh_degree, double opacity,
                                   double flatness, int knn);

// Builds the Gaussians on `vertices` (the posed mesh, in world coordinates) with the model's faces and
// labels. Positions are not centred here; see CenterCloud.
io::GaussianCloud BodyToGaussians(const BodyModel& model, const RowMatrixX3d& vertices,
                                  const BodyGaussianOptions& options);

// The unit normal of face (a, b, c), (b − a) × (c − a) normalised (+Y for a degenerate face), and the point a
// binding places on it: b0·a + b1·b + (1 − b0 − b1)·c + offset·n — smpl2gs's placement (offset 0 at creation)
// and the rule `animate` re-poses every bound Gaussian with. Inline and templated for the per-frame loops.
template <class T>
Eigen::Matrix<T, 3, 1> FaceUnitNormal(const Eigen::Matrix<T, 3, 1>& a, const Eigen::Matrix<T, 3, 1>& b,
                                      const Eigen::Matrix<T, 3, 1>& c) {
    const Eigen::Matrix<T, 3, 1> n = (b - a).cross(c - a);
    const T len2 = n.squaredNorm();
    return len2 > T(0) ? Eigen::Matrix<T, 3, 1>(n / std::sqrt(len2)) : Eigen::Matrix<T, 3, 1>::UnitY();
}
template <class T>
Eigen::Matrix<T, 3, 1> BoundPoint(const Eigen::Matrix<T, 3, 1>& a, const Eigen::Matrix<T, 3, 1>& b,
                                  const Eigen::Matrix<T, 3, 1>& c, T b0, T b1, T offset) {
    return b0 * a + b1 * b + (T(1) - b0 - b1) * c + offset * FaceUnitNormal(a, b, c);
}

// Initial scale of each point: √(mean squared distance to its k nearest neighbours) (3DGS), via a CGAL k-d
// tree, in parallel. Coincident points get the smallest positive spacing found.
std::vector<double> NearestNeighbourSpacing(const RowMatrixX3d& points, int k);

}  // namespace gh::body
