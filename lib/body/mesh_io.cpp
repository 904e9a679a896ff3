#include "body/mesh_io.h"

#include <OpenMesh/Core/IO/MeshIO.hh>
#include <OpenMesh/Core/Mesh/PolyMesh_ArrayKernelT.hh>
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <filesystem>

#include "body/body_gaussians.h"
#include "io/error.h"
#include "io/ply.h"

namespace gh::body {

void WriteBodyMesh(const std::string& path, const RowMatrixX3d& vertices, const RowMatrixX3i& faces,
                   const std::vector<uint8_t>& part_labels) {
    const int64_t V = vertices.rows(), F = faces.rows();
    if (F > 0 && (faces.minCoeff() < 0 || faces.maxCoeff() >= V)) {
        throw Error(path + ": face indices out of range for " + std::to_string(V) + " vertices");
    }
    io::PlyFile ply;
    ply.comments.push_back("posed body mesh; vertex colours and 'part' give the body part");
    io::PlyElement& vertex = ply.AddElement("vertex", V);
    std::vector<float> xyz[3];
    std::vector<uint8_t> rgb[3], part(static_cast<size_t>(V));
    for (int k = 0; k < 3; ++k) {
        xyz[k].resize(V);
        rgb[k].resize(V);
    }
    for (int64_t v = 0; v < V; ++v) {
        const int label = v < static_cast<int64_t>(part_labels.size()) ? int{part_labels[v]} : int{kTorso};
        const Eigen::Vector3d c = PartColor(label);
        for (int k = 0; k < 3; ++k) {
            xyz[k][v] = static_cast<float>(vertices(v, k));
            rgb[k][v] = static_cast<uint8_t>(std::lround(255 * std::clamp(c[k], 0.0, 1.0)));
        }
        part[v] = static_cast<uint8_t>(label);
    }
    const char* axes[3] = {"x", "y", "z"};
    const char* channels[3] = {"red", "green", "blue"};
    for (int k = 0; k < 3; ++k) vertex.SetColumn(axes[k], io::PlyType::kFloat32, xyz[k]);
    for (int k = 0; k < 3; ++k) vertex.SetColumn(channels[k], io::PlyType::kUInt8, rgb[k]);
    vertex.SetColumn("part", io::PlyType::kUInt8, part);
    std::vector<std::vector<int64_t>> rows(static_cast<size_t>(F));
    for (int64_t f = 0; f < F; ++f) rows[f] = {faces(f, 0), faces(f, 1), faces(f, 2)};
    ply.AddElement("face", F).SetListColumn("vertex_indices", io::PlyType::kUInt8, io::PlyType::kInt32, rows);
    io::WritePly(path, ply);
}

TriangleMesh ReadTriangleMesh(const std::string& path) {
    using Mesh = OpenMesh::PolyMesh_ArrayKernelT<>;
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) throw InputError(path, "", "no such mesh file");
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (ext != ".obj" && ext != ".off" && ext != ".stl" && ext != ".ply") {
        throw InputError(path, "", "unknown mesh format '" + ext + "', expected .obj, .off, .stl or .ply");
    }
    Mesh mesh;
    OpenMesh::IO::Options opt;
    // Colours asked for; read_mesh leaves set only what the file had. Not for STL: the format has no standard
    // colour, and OpenMesh's STL reader keeps the flags while leaving the colours uninitialised.
    if (ext != ".stl") {
        mesh.request_vertex_colors();
        mesh.request_face_colors();
        opt = OpenMesh::IO::Options::VertexColor | OpenMesh::IO::Options::FaceColor;
    }
    // OpenMesh reports failures on its own log streams; keep stderr to our one line.
    omerr().disable();
    omlog().disable();
    const bool ok = OpenMesh::IO::read_mesh(mesh, path, opt);
    omerr().enable();
    omlog().enable();
    if (!ok)
        throw InputError(path, "", "cannot read the mesh (malformed or truncated " + ext.substr(1) + ")");
    TriangleMesh out;
    out.vertices.resize(static_cast<Eigen::Index>(mesh.n_vertices()), 3);
    for (const auto& v : mesh.vertices()) {
        const auto& p = mesh.point(v);
        for (int k = 0; k < 3; ++k) {
            if (!std::isfinite(p[k])) {
                throw InputError(path, "vertex " + std::to_string(v.idx()), "has a non-finite coordinate");
            }
            out.vertices(v.idx(), k) = p[k];
        }
    }
    // Vec3uc colours: OpenMesh's readers scale float colours in the file to 0..255.
    const auto rgb = [](const Mesh::Color& c) -> Eigen::Vector3d {
        return Eigen::Vector3d(c[0], c[1], c[2]) / 255.0;
    };
    const bool vertex_colors = opt.check(OpenMesh::IO::Options::VertexColor);
    const bool face_colors = opt.check(OpenMesh::IO::Options::FaceColor);
    if (vertex_colors) {
        out.vertex_colors.resize(out.vertices.rows(), 3);
        for (const auto& v : mesh.vertices()) out.vertex_colors.row(v.idx()) = rgb(mesh.color(v)).transpose();
    }
    std::vector<std::array<int, 3>> tris;
    std::vector<Eigen::Vector3d> tri_colors;
    for (const auto& f : mesh.faces()) {
        std::vector<int> ids;
        for (const auto& v : mesh.fv_range(f)) ids.push_back(v.idx());
        for (size_t i = 1; i + 1 < ids.size(); ++i) {
            tris.push_back({ids[0], ids[i], ids[i + 1]});
            if (face_colors) tri_colors.push_back(rgb(mesh.color(f)));
        }
    }
    if (tris.empty()) throw InputError(path, "", "holds no triangle");
    out.faces.resize(static_cast<Eigen::Index>(tris.size()), 3);
    for (size_t f = 0; f < tris.size(); ++f) {
        for (int k = 0; k < 3; ++k) out.faces(static_cast<Eigen::Index>(f), k) = tris[f][k];
    }
    if (face_colors) {
        out.face_colors.resize(static_cast<Eigen::Index>(tri_colors.size()), 3);
        for (size_t f = 0; f < tri_colors.size(); ++f)
            out.face_colors.row(static_cast<Eigen::Index>(f)) = tri_colors[f].transpose();
    }
    return out;
}

}  // namespace gh::body
