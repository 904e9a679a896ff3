#include "body/mesh_gaussians.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "body/body_gaussians.h"
#include "io/error.h"

namespace gh::body {

int64_t DefaultMeshGaussianCount(double area) {
    const double n = std::round(kMeshGaussiansPerSquareMetre * std::max(area, 0.0));
    return std::clamp<int64_t>(std::isfinite(n) ? static_cast<int64_t>(std::min(n, 1e12)) : kMeshGaussiansMax,
                               kMeshGaussiansMin, kMeshGaussiansMax);
}

double MeshArea(const TriangleMesh& m) {
    double total = 0;
    for (Eigen::Index f = 0; f < m.faces.rows(); ++f) {
        const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                              c = m.vertices.row(m.faces(f, 2));
        total += 0.5 * (b - a).cross(c - a).norm();
    }
    return total;
}

MeshColorSource ColorSourceOf(const TriangleMesh& m) {
    if (m.vertex_colors.rows() > 0 && m.vertex_colors.rows() == m.vertices.rows())
        return MeshColorSource::kVertex;
    if (m.face_colors.rows() > 0 && m.face_colors.rows() == m.faces.rows()) return MeshColorSource::kFace;
    return MeshColorSource::kConstant;
}

Eigen::Vector3d MeshColorAt(const TriangleMesh& m, int64_t face, const Eigen::Vector3d& w,
                            const Eigen::Vector3d& fallback) {
    switch (ColorSourceOf(m)) {
        case MeshColorSource::kVertex: {
            Eigen::Vector3d c = Eigen::Vector3d::Zero();
            for (int k = 0; k < 3; ++k) c += w[k] * m.vertex_colors.row(m.faces(face, k)).transpose();
            return c;
        }
        case MeshColorSource::kFace:
            return m.face_colors.row(face).transpose();
        case MeshColorSource::kConstant:
            break;
    }
    return fallback;
}

io::GaussianCloud MeshToGaussians(const TriangleMesh& mesh, const MeshGaussianOptions& o,
                                  const std::string& source) {
    if (o.count < 0) throw Error("--count must be >= 0");
    if (mesh.faces.rows() > 0 &&
        (mesh.faces.minCoeff() < 0 || mesh.faces.maxCoeff() >= mesh.vertices.rows())) {
        throw InputError(source, "", "a face indexes a vertex out of range");
    }
    const int64_t count = o.count > 0 ? o.count : DefaultMeshGaussianCount(MeshArea(mesh));
    std::mt19937_64 rng(o.seed);
    SurfaceSamples s = SampleSurface(mesh.vertices, mesh.faces, count, rng, source, "");
    std::vector<Eigen::Vector3d> rgb(count);
    for (int64_t i = 0; i < count; ++i) {
        rgb[i] = MeshColorAt(mesh, s.face[i], s.weights[i], o.color).cwiseMax(0.0).cwiseMin(1.0);
    }
    return SurfaceGaussians(s.points, s.normals, s.tangents, rgb, o.sh_degree, o.opacity, o.flatness, o.knn);
}

}  // namespace gh::body
