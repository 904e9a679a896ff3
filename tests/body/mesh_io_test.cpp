// The posed-mesh PLY writer (through io/ply) and the OpenMesh reader for user meshes.
#include "body/mesh_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <fstream>

#include "io/error.h"
#include "io/ply.h"

namespace gh::body {
namespace {

namespace fs = std::filesystem;

fs::path TempDir() {
    fs::path dir = fs::temp_directory_path() / ("gh_mesh_io_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    return dir;
}

void WriteText(const fs::path& path, const std::string& text) {
    std::ofstream(path, std::ios::binary) << text;
}

TEST(WriteBodyMesh, FacesKeepTheirOrderAndPartsTheirLabels) {
    const fs::path dir = TempDir();
    RowMatrixX3d v(4, 3);
    v << 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1;
    RowMatrixX3i f(3, 3);
    f << 0, 1, 2, 0, 2, 3, 0, 3, 1;  // the second and third share the edge 0–3 the other way round
    WriteBodyMesh((dir / "m.ply").string(), v, f, {kHead, kLeftArm, kTorso, kRightLeg});
    const io::PlyFile ply = io::ReadPly((dir / "m.ply").string());
    EXPECT_EQ(ply.format, io::PlyFormat::kBinaryLittleEndian);
    const io::PlyElement& vert = ply.Element("vertex");
    ASSERT_EQ(vert.count(), 4);
    EXPECT_EQ(vert.Column<float>("y")[2], 1.0f);
    EXPECT_EQ(vert.Column<int>("part"), (std::vector<int>{kHead, kLeftArm, kTorso, kRightLeg}));
    EXPECT_EQ(vert.Property("red").type, io::PlyType::kUInt8);
    const auto rows = ply.Element("face").ListColumn("vertex_indices");
    ASSERT_EQ(rows.size(), 3u);
    EXPECT_EQ(rows[1], (std::vector<int64_t>{0, 2, 3}));
    EXPECT_EQ(rows[2], (std::vector<int64_t>{0, 3, 1}));
    fs::remove_all(dir);
}

TEST(WriteBodyMesh, RejectsOutOfRangeFacesAndWritesNothing) {
    const fs::path dir = TempDir();
    RowMatrixX3d v = RowMatrixX3d::Zero(3, 3);
    RowMatrixX3i f(1, 3);
    f << 0, 1, 3;
    EXPECT_THROW(WriteBodyMesh((dir / "m.ply").string(), v, f, {}), Error);
    EXPECT_FALSE(fs::exists(dir / "m.ply"));
    EXPECT_TRUE(fs::is_empty(dir));
    fs::remove_all(dir);
}

TEST(ReadTriangleMesh, ObjOffAndStlGiveTheSameTriangles) {
    const fs::path dir = TempDir();
    // A unit square as one quad (OBJ, OFF: fan-triangulated) and as two triangles (STL).
    WriteText(dir / "sq.obj", "# square\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nf 1 2 3 4\n");
    WriteText(dir / "sq.off", "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n");
    WriteText(dir / "sq.stl",
              "solid sq\n"
              "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 1 1 0\nendloop\nendfacet\n"
              "facet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 1 0\nvertex 0 1 0\nendloop\nendfacet\n"
              "endsolid sq\n");
    for (const char* name : {"sq.obj", "sq.off", "sq.stl"}) {
        const TriangleMesh m = ReadTriangleMesh((dir / name).string());
        ASSERT_EQ(m.faces.rows(), 2) << name;
        ASSERT_EQ(m.vertices.rows(), 4) << name;
        double area = 0;
        for (int f = 0; f < 2; ++f) {
            const Eigen::Vector3d a = m.vertices.row(m.faces(f, 0)), b = m.vertices.row(m.faces(f, 1)),
                                  c = m.vertices.row(m.faces(f, 2));
            area += 0.5 * (b - a).cross(c - a).z();  // counter-clockwise seen from +Z
        }
        EXPECT_NEAR(area, 1.0, 1e-12) << name;
    }
    fs::remove_all(dir);
}

TEST(ReadTriangleMesh, BadFilesNameTheFile) {
    const fs::path dir = TempDir();
    WriteText(dir / "empty.obj", "# nothing\n");
    WriteText(dir / "cut.off", "OFF\n4 1 0\n0 0 0\n1 0\n");
    WriteText(dir / "nan.obj", "v 0 0 0\nv nan 0 0\nv 0 1 0\nf 1 2 3\n");
    WriteText(dir / "mesh.xyz", "0 0 0\n");
    for (const char* name : {"empty.obj", "cut.off", "nan.obj", "mesh.xyz", "missing.obj"}) {
        const std::string path = (dir / name).string();
        try {
            ReadTriangleMesh(path);
            ADD_FAILURE() << name << " was accepted";
        } catch (const InputError& e) {
            EXPECT_EQ(e.file(), path);
            EXPECT_EQ(std::string(e.what()).find('\n'), std::string::npos) << e.what();
        }
    }
    fs::remove_all(dir);
}

}  // namespace
}  // namespace gh::body
