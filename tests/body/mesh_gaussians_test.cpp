// Surface Gaussians on plain meshes (mesh2gs): area-uniform sampling, points on the surface, colours from the
// vertices or faces, determinism per seed, and the colours ReadTriangleMesh reads.
#include "body/mesh_gaussians.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "io/error.h"

namespace gh::body {
namespace {

namespace fs = std::filesystem;

// Two triangles in the z = 0 plane: face 0 of area 0.5 (x in [0, 1]), face 1 of area 1.5 (x in [2, 5]), both
// counter-clockwise seen from +Z.
TriangleMesh TwoTriangles() {
    TriangleMesh m;
    m.vertices.resize(6, 3);
    m.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 2, 0, 0, 5, 0, 0, 2, 1, 0;
    m.faces.resize(2, 3);
    m.faces << 0, 1, 2, 3, 4, 5;
    return m;
}

Eigen::Vector3d Rgb(const io::GaussianCloud& c, int64_t i) {
    const int K = c.num_sh();
    return Eigen::Vector3d(c.sh[i * K * 3], c.sh[i * K * 3 + 1], c.sh[i * K * 3 + 2]) * io::kShC0 +
           Eigen::Vector3d::Constant(0.5);
}

Eigen::Vector3d Mean(const io::GaussianCloud& c, int64_t i) {
    return Eigen::Vector3d(c.means[3 * i], c.means[3 * i + 1], c.means[3 * i + 2]);
}

// Barycentrics of p (in the z = 0 plane) in face f.
Eigen::Vector3d Barycentrics(const TriangleMesh& m, int f, const Eigen::Vector3d& p) {
    const Eigen::Vector2d a = m.vertices.row(m.faces(f, 0)).head<2>(),
                          b = m.vertices.row(m.faces(f, 1)).head<2>(),
                          c = m.vertices.row(m.faces(f, 2)).head<2>();
    Eigen::Matrix2d t;
    t << b - a, c - a;
    const Eigen::Vector2d uv = t.inverse() * (p.head<2>() - a);
    return {1 - uv[0] - uv[1], uv[0], uv[1]};
}

TEST(MeshToGaussians, SamplesAreAreaUniformAndOnTheSurface) {
    const TriangleMesh m = TwoTriangles();
    MeshGaussianOptions o;
    o.count = 20000;
    const io::GaussianCloud c = MeshToGaussians(m, o, "two.ply");
    ASSERT_EQ(c.size(), 20000);
    int in_small = 0;
    Eigen::Vector3d mean_w = Eigen::Vector3d::Zero();
    for (int64_t i = 0; i < c.size(); ++i) {
        const Eigen::Vector3d p = Mean(c, i);
        EXPECT_EQ(p.z(), 0.0f);
        const int f = p.x() < 1.5 ? 0 : 1;
        const Eigen::Vector3d w = Barycentrics(m, f, p);
        ASSERT_GE(w.minCoeff(), -1e-6) << i;  // inside its triangle
        in_small += f == 0;
        if (f == 1) mean_w += w;
        // Flat along the face normal (±Z): the rotated z axis.
        const Eigen::Quaternionf q(c.quats[4 * i], c.quats[4 * i + 1], c.quats[4 * i + 2],
                                   c.quats[4 * i + 3]);
        EXPECT_NEAR(std::abs((q * Eigen::Vector3f::UnitZ()).z()), 1.0f, 1e-5f);
        EXPECT_NEAR(c.log_scales[3 * i + 2] - c.log_scales[3 * i], std::log(o.flatness), 1e-5);
    }
    // Face 0 holds a quarter of the area: binomial, σ = √(n·p·(1−p)) ≈ 61; allow 5σ.
    EXPECT_NEAR(in_small, 5000, 5 * 61.3);
    // Uniform within a triangle: each barycentric coordinate averages 1/3 (σ of one ≈ 0.236/√15000).
    mean_w /= c.size() - in_small;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean_w[k], 1.0 / 3.0, 5 * 0.236 / std::sqrt(15000.0));
    EXPECT_NEAR(1.0 / (1.0 + std::exp(-c.opacities[0])), o.opacity, 1e-6);
    EXPECT_TRUE(c.binding.empty());  // no body to bind to
}

TEST(MeshToGaussians, VertexColoursInterpolateBarycentrically) {
    TriangleMesh m = TwoTriangles();
    m.vertex_colors.resize(6, 3);
    m.vertex_colors << 1, 0, 0, 0, 1, 0, 0, 0, 1, 0.2, 0.4, 0.6, 0.2, 0.4, 0.6, 0.2, 0.4, 0.6;
    ASSERT_EQ(ColorSourceOf(m), MeshColorSource::kVertex);
    // At a corner: exactly that vertex's colour.
    const Eigen::Vector3d grey(0.6, 0.6, 0.6);
    for (int k = 0; k < 3; ++k) {
        EXPECT_EQ(MeshColorAt(m, 0, Eigen::Vector3d::Unit(k), grey), m.vertex_colors.row(k).transpose());
    }
    MeshGaussianOptions o;
    o.count = 2000;
    o.sh_degree = 1;
    const io::GaussianCloud c = MeshToGaussians(m, o, "two.ply");
    ASSERT_EQ(c.num_sh(), 4);
    for (int64_t i = 0; i < c.size(); ++i) {
        const Eigen::Vector3d p = Mean(c, i);
        if (p.x() < 1.5) {
            // Face 0's colours are the identity: RGB = the barycentrics of the point.
            EXPECT_LT((Rgb(c, i) - Barycentrics(m, 0, p)).cwiseAbs().maxCoeff(), 1e-5) << i;
        } else {
            EXPECT_LT((Rgb(c, i) - Eigen::Vector3d(0.2, 0.4, 0.6)).cwiseAbs().maxCoeff(), 1e-6) << i;
        }
        for (int k = 1; k < 4; ++k) EXPECT_EQ(c.sh[(i * 4 + k) * 3], 0.0f);  // higher bands start at zero
    }
}

TEST(MeshToGaussians, FaceColoursThenTheConstant) {
    TriangleMesh m = TwoTriangles();
    m.face_colors.resize(2, 3);
    m.face_colors << 1, 0.5, 0, 0, 0.25, 1;
    ASSERT_EQ(ColorSourceOf(m), MeshColorSource::kFace);
    MeshGaussianOptions o;
    o.count = 500;
    io::GaussianCloud c = MeshToGaussians(m, o, "two.ply");
    for (int64_t i = 0; i < c.size(); ++i) {
        const int f = Mean(c, i).x() < 1.5 ? 0 : 1;
        EXPECT_LT((Rgb(c, i) - m.face_colors.row(f).transpose()).cwiseAbs().maxCoeff(), 1e-6);
    }
    m.face_colors.resize(0, 3);
    ASSERT_EQ(ColorSourceOf(m), MeshColorSource::kConstant);
    o.color = {0.1, 0.2, 0.3};
    c = MeshToGaussians(m, o, "two.ply");
    for (int64_t i = 0; i < c.size(); ++i) EXPECT_LT((Rgb(c, i) - o.color).cwiseAbs().maxCoeff(), 1e-6);
}

TEST(MeshToGaussians, DeterministicPerSeed) {
    const TriangleMesh m = TwoTriangles();
    MeshGaussianOptions o;
    o.count = 300;
    o.seed = 7;
    const io::GaussianCloud a = MeshToGaussians(m, o, "m"), b = MeshToGaussians(m, o, "m");
    EXPECT_EQ(a.means, b.means);
    EXPECT_EQ(a.quats, b.quats);
    EXPECT_EQ(a.log_scales, b.log_scales);
    o.seed = 8;
    EXPECT_NE(MeshToGaussians(m, o, "m").means, a.means);
}

TEST(MeshToGaussians, DefaultCountFollowsTheArea) {
    EXPECT_EQ(DefaultMeshGaussianCount(0.1), 5000);
    EXPECT_EQ(DefaultMeshGaussianCount(1e-4), kMeshGaussiansMin);
    EXPECT_EQ(DefaultMeshGaussianCount(5.0), kMeshGaussiansMax);
    EXPECT_EQ(DefaultMeshGaussianCount(1e300), kMeshGaussiansMax);
    TriangleMesh m = TwoTriangles();
    m.vertices *= 0.1;  // area 0.02 m² → 1,000
    EXPECT_NEAR(MeshArea(m), 0.02, 1e-12);
    EXPECT_EQ(MeshToGaussians(m, {}, "m").size(), 1000);
}

TEST(MeshToGaussians, ZeroAreaAndBadIndicesNameTheMesh) {
    TriangleMesh m = TwoTriangles();
    m.vertices.col(1).setZero();  // every triangle collapses onto the x axis
    try {
        MeshToGaussians(m, {}, "flat.obj");
        ADD_FAILURE() << "a zero-area mesh was accepted";
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "flat.obj");
    }
    m = TwoTriangles();
    m.faces(1, 2) = 6;
    EXPECT_THROW(MeshToGaussians(m, {}, "bad.obj"), InputError);
}

TEST(ReadTriangleMesh, ReadsVertexAndFaceColours) {
    const fs::path dir = fs::temp_directory_path() / ("gh_mesh_gaussians_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const auto write = [&](const char* name, const std::string& text) {
        std::ofstream(dir / name, std::ios::binary) << text;
        return (dir / name).string();
    };
    const std::string header =
        "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n";
    const std::string vc =
        write("vc.ply", header +
                            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                            "element face 1\nproperty list uchar int vertex_indices\n"
                            "end_header\n0 0 0 255 0 0\n1 0 0 0 255 0\n1 1 0 0 0 255\n"
                            "0 1 0 51 102 153\n4 0 1 2 3\n");
    const std::string fc =
        write("fc.ply", header +
                            "element face 2\nproperty list uchar int vertex_indices\n"
                            "property uchar red\nproperty uchar green\nproperty uchar blue\n"
                            "end_header\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n"
                            "4 0 1 2 3 255 0 0\n3 0 2 3 0 0 255\n");
    const std::string obj = write("vc.obj", "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nf 1 2 3\n");
    const std::string off = write("plain.off", "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");

    TriangleMesh m = ReadTriangleMesh(vc);
    ASSERT_EQ(ColorSourceOf(m), MeshColorSource::kVertex);
    EXPECT_EQ(m.vertex_colors.row(3), Eigen::RowVector3d(0.2, 0.4, 0.6));
    m = ReadTriangleMesh(fc);
    ASSERT_EQ(ColorSourceOf(m), MeshColorSource::kFace);
    ASSERT_EQ(m.face_colors.rows(), 3);  // the quad's two fan triangles share its colour
    EXPECT_EQ(m.face_colors.row(0), Eigen::RowVector3d(1, 0, 0));
    EXPECT_EQ(m.face_colors.row(1), Eigen::RowVector3d(1, 0, 0));
    EXPECT_EQ(m.face_colors.row(2), Eigen::RowVector3d(0, 0, 1));
    m = ReadTriangleMesh(obj);
    ASSERT_EQ(ColorSourceOf(m), MeshColorSource::kVertex);
    EXPECT_EQ(m.vertex_colors.row(1), Eigen::RowVector3d(0, 1, 0));
    EXPECT_EQ(ColorSourceOf(ReadTriangleMesh(off)), MeshColorSource::kConstant);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace gh::body
