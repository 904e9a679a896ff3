#include "body/body_gaussians.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "synthetic_model.h"

namespace gh::body {
namespace {

// A unit square in the y = 0 plane split into two triangles of equal area, normals +Y; part labels 0 and 5.
BodyModel MakeSquare() {
    BodyModel m = testing::MakeSyntheticModel();
    m.v_template.resize(4, 3);
    m.v_template << 0, 0, 0, 1, 0, 0, 1, 0, -1, 0, 0, -1;
    m.faces.resize(2, 3);
    m.faces << 0, 1, 2, 0, 2, 3;
    m.part_labels = {0, 0, 5, 5};
    return m;
}

TEST(NearestNeighbourSpacing, RegularGridGivesTheStep) {
    RowMatrixX3d grid(1000, 3);
    int i = 0;
    for (int x = 0; x < 10; ++x)
        for (int y = 0; y < 10; ++y)
            for (int z = 0; z < 10; ++z) grid.row(i++) << 0.05 * x, 0.05 * y, 0.05 * z;
    std::vector<double> s = NearestNeighbourSpacing(grid, 3);
    // Interior points have 6 neighbours at the step: the mean of the 3 nearest squared distances is step².
    EXPECT_NEAR(s[5 * 100 + 5 * 10 + 5], 0.05, 1e-12);
    for (double v : s) EXPECT_NEAR(v, 0.05, 1e-12);
}

TEST(BodyToGaussians, VertexModeBindsEachVertexToAFaceCorner) {
    BodyModel m = MakeSquare();
    BodyGaussianOptions o;
    o.color = ColorScheme::kParts;
    io::GaussianCloud c = BodyToGaussians(m, m.v_template, o);
    ASSERT_EQ(c.size(), 4);
    for (int v = 0; v < 4; ++v) {
        int f = c.binding.face[v];
        ASSERT_GE(f, 0);
        double b2 = 1.0 - c.binding.b0[v] - c.binding.b1[v];
        Eigen::Vector3d p = c.binding.b0[v] * m.v_template.row(m.faces(f, 0)) +
                            c.binding.b1[v] * m.v_template.row(m.faces(f, 1)) +
                            b2 * m.v_template.row(m.faces(f, 2));
        EXPECT_LT((p - m.v_template.row(v).transpose()).norm(), 1e-7);
        EXPECT_EQ(c.binding.part[v], m.part_labels[v]);
        // Flat along the normal: the third axis (smallest scale) is the rotated z axis, which is ±Y here.
        Eigen::Quaternionf q(c.quats[4 * v], c.quats[4 * v + 1], c.quats[4 * v + 2], c.quats[4 * v + 3]);
        EXPECT_NEAR(std::abs((q * Eigen::Vector3f::UnitZ()).y()), 1.0f, 1e-6f);
        EXPECT_NEAR(c.log_scales[3 * v + 2] - c.log_scales[3 * v], std::log(o.flatness), 1e-6);
        // Parts colour: RGB = 0.5 + C0 · f_dc.
        Eigen::Vector3d rgb = PartColor(m.part_labels[v]);
        for (int ch = 0; ch < 3; ++ch) EXPECT_NEAR(0.5 + io::kShC0 * c.sh[v * 3 + ch], rgb[ch], 1e-6);
        EXPECT_NEAR(1.0 / (1.0 + std::exp(-c.opacities[v])), 0.1, 1e-6);
    }
}

TEST(BodyToGaussians, SurfaceSamplesAreUniformOnTheMesh) {
    BodyModel m = MakeSquare();
    m.v_template.row(2) << 3, 0, -1;  // face 0 now has area 0.5, face 1 area 1.5
    BodyGaussianOptions o;
    o.mode = GaussianMode::kSurface;
    o.count = 20000;
    o.seed = 7;
    io::GaussianCloud c = BodyToGaussians(m, m.v_template, o);
    ASSERT_EQ(c.size(), 20000);
    int on_face0 = 0;
    Eigen::Vector3d mean_bary = Eigen::Vector3d::Zero();
    for (int i = 0; i < c.size(); ++i) {
        on_face0 += c.binding.face[i] == 0;
        double b0 = c.binding.b0[i], b1 = c.binding.b1[i];
        ASSERT_GE(b0, 0);
        ASSERT_GE(b1, 0);
        ASSERT_LE(b0 + b1, 1 + 1e-6);
        mean_bary += Eigen::Vector3d(b0, b1, 1 - b0 - b1);
        EXPECT_NEAR(c.means[3 * i + 1], 0.0, 1e-7);  // on the plane
    }
    mean_bary /= c.size();
    // Area-weighted: 1/4 of the samples on face 0 (binomial σ ≈ 0.003); uniform in each triangle: mean
    // barycentrics 1/3 each (σ ≈ 0.002).
    EXPECT_NEAR(on_face0 / 20000.0, 0.25, 0.015);
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(mean_bary[k], 1.0 / 3.0, 0.01);
    // Reproducible for a seed, different for another.
    io::GaussianCloud again = BodyToGaussians(m, m.v_template, o);
    EXPECT_EQ(again.means, c.means);
    EXPECT_EQ(again.sh, c.sh);
    o.seed = 8;
    EXPECT_NE(BodyToGaussians(m, m.v_template, o).means, c.means);
}

TEST(BodyToGaussians, ShDegreeAndRandomColours) {
    BodyModel m = MakeSquare();
    BodyGaussianOptions o;
    o.sh_degree = 3;
    io::GaussianCloud c = BodyToGaussians(m, m.v_template, o);
    ASSERT_EQ(c.num_sh(), 16);
    ASSERT_EQ(c.sh.size(), 4u * 16 * 3);
    for (int v = 0; v < 4; ++v) {
        for (int ch = 0; ch < 3; ++ch) {
            double rgb = 0.5 + io::kShC0 * c.sh[(v * 16) * 3 + ch];
            EXPECT_GE(rgb, 0.0);
            EXPECT_LT(rgb, 1.0);
        }
        for (int k = 1; k < 16; ++k)
            for (int ch = 0; ch < 3; ++ch) EXPECT_EQ(c.sh[(v * 16 + k) * 3 + ch], 0.0f);
    }
}

}  // namespace
}  // namespace gh::body
