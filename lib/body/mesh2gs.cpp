#include "body/mesh2gs.h"

#include <cmath>
#include <cstdio>

#include "cli/log.h"
#include "io/error.h"
#include "io/file.h"

namespace gh::body {
namespace {

// PLY comments are single lines.
std::string OneLine(std::string s) {
    for (char& c : s) {
        if (c == '\n' || c == '\r') c = ' ';
    }
    return s;
}

const char* ColorSourceName(MeshColorSource s) {
    switch (s) {
        case MeshColorSource::kVertex:
            return "vertex";
        case MeshColorSource::kFace:
            return "face";
        case MeshColorSource::kConstant:
            break;
    }
    return "constant";
}

}  // namespace

void Mesh2gsOptions::Check() const {
    const MeshGaussianOptions& g = gaussians;
    if (mesh_path.empty()) throw UsageError("a mesh file is required");
    if (g.count < 0 || g.count > 50'000'000)
        throw UsageError("--count must be in [0, 50000000] (0: automatic)");
    if (g.sh_degree < 0 || g.sh_degree > 3) throw UsageError("--sh-degree must be 0..3");
    if (!(g.opacity > 0 && g.opacity < 1)) throw UsageError("--opacity must lie in (0, 1)");
    if (!(g.flatness > 0 && g.flatness <= 1)) throw UsageError("--flatness must lie in (0, 1]");
    for (int c = 0; c < 3; ++c) {
        if (!(g.color[c] >= 0 && g.color[c] <= 1)) throw UsageError("--color values must lie in [0, 1]");
    }
    if (!(std::isfinite(scale) && scale > 0)) throw UsageError("--scale must be a positive number");
    if (output.empty()) throw UsageError("-o must name a file or '-'");
}

Mesh2gsResult RunMesh2gs(const Mesh2gsOptions& o) {
    o.Check();
    io::AtomicFile(o.output).CheckWritable();  // fail on an unwritable target before any work

    TriangleMesh mesh = ReadTriangleMesh(o.mesh_path);
    Mesh2gsResult result;
    if (o.center) {
        // The bounding box of the vertices the faces use (stray vertices do not move it).
        Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
        for (Eigen::Index f = 0; f < mesh.faces.rows(); ++f) {
            for (int k = 0; k < 3; ++k) {
                const Eigen::Vector3d p = mesh.vertices.row(mesh.faces(f, k)).transpose();
                lo = lo.cwiseMin(p);
                hi = hi.cwiseMax(p);
            }
        }
        result.center = 0.5 * (lo + hi);
    }
    mesh.vertices = (mesh.vertices.rowwise() - result.center.transpose()) * o.scale;
    result.colors = ColorSourceOf(mesh);
    result.area = MeshArea(mesh);
    cli::Verbose(o.mesh_path + ": " + std::to_string(mesh.vertices.rows()) + " vertices, " +
                 std::to_string(mesh.faces.rows()) + " triangles, area " + std::to_string(result.area) +
                 ", colours: " + ColorSourceName(result.colors));

    io::GaussianCloud cloud = MeshToGaussians(mesh, o.gaussians, o.mesh_path);
    result.num_gaussians = cloud.size();

    char center[128], scale[64];
    std::snprintf(center, sizeof(center), "center %.9g %.9g %.9g", result.center.x(), result.center.y(),
                  result.center.z());
    std::snprintf(scale, sizeof(scale), "scale %.9g", o.scale);
    std::string colors = std::string("colors ") + ColorSourceName(result.colors);
    if (result.colors == MeshColorSource::kConstant) {
        char rgb[96];
        std::snprintf(rgb, sizeof(rgb), " %.6g %.6g %.6g", o.gaussians.color.x(), o.gaussians.color.y(),
                      o.gaussians.color.z());
        colors += rgb;
    }
    cloud.comments = {
        "generator " + cli::VersionString("mesh2gs"),
        OneLine("mesh " + o.mesh_path),
        std::string(center) + " (subtracted from the mesh before scaling)",
        scale,
        colors,
        "count " + std::to_string(cloud.size()),
    };
    io::WriteGaussianPly(o.output, cloud);
    cli::Info("wrote " + std::to_string(cloud.size()) + " Gaussians to " + o.output +
              " (colours: " + ColorSourceName(result.colors) + ")");
    return result;
}

}  // namespace gh::body
