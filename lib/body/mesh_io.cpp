#include "body/mesh_io.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "body/body_gaussians.h"
#include "io/error.h"

namespace gh::body {
namespace {

struct MeshTraits : public OpenMesh::DefaultTraits {
    VertexAttributes(OpenMesh::Attributes::Color);
};
using Mesh = OpenMesh::TriMesh_ArrayKernelT<MeshTraits>;

}  // namespace

void WriteBodyMesh(const std::string& path, const RowMatrixX3d& vertices, const RowMatrixX3i& faces,
                   const std::vector<uint8_t>& part_labels) {
    Mesh mesh;
    mesh.request_vertex_colors();
    std::vector<Mesh::VertexHandle> handles;
    handles.reserve(vertices.rows());
    for (Eigen::Index v = 0; v < vertices.rows(); ++v) {
        auto h = mesh.add_vertex(Mesh::Point(vertices(v, 0), vertices(v, 1), vertices(v, 2)));
        Eigen::Vector3d c = PartColor(v < static_cast<Eigen::Index>(part_labels.size()) ? int{part_labels[v]} : int{kTorso});
        mesh.set_color(h, Mesh::Color(static_cast<unsigned char>(255 * c.x()), static_cast<unsigned char>(255 * c.y()),
                                      static_cast<unsigned char>(255 * c.z())));
        handles.push_back(h);
    }
    int64_t rejected = 0;
    for (Eigen::Index f = 0; f < faces.rows(); ++f) {
        auto fh = mesh.add_face(handles[faces(f, 0)], handles[faces(f, 1)], handles[faces(f, 2)]);
        if (!fh.is_valid()) ++rejected;
    }
    if (rejected > 0) {
        throw Error(path + ": " + std::to_string(rejected) + " faces are not manifold and cannot be written");
    }

    // OpenMesh picks the writer from the extension, so the temporary name ends in .ply too.
    std::filesystem::path target(path);
    std::string dir = target.parent_path().empty() ? "." : target.parent_path().string();
    std::string tmp = dir + "/." + target.filename().string() + ".tmpXXXXXX.ply";
    int fd = ::mkstemps(tmp.data(), 4);
    if (fd < 0) throw Error(path + ": cannot write: " + std::strerror(errno));
    ::fchmod(fd, 0644);
    ::close(fd);
    OpenMesh::IO::Options opt = OpenMesh::IO::Options::Binary | OpenMesh::IO::Options::VertexColor;
    bool ok = OpenMesh::IO::write_mesh(mesh, tmp, opt);
    if (!ok || std::rename(tmp.c_str(), path.c_str()) != 0) {
        std::remove(tmp.c_str());
        throw Error(path + ": cannot write the mesh");
    }
}

}  // namespace gh::body
