// SH basis against the associated-Legendre definition, orthonormality, and the VJP against finite
// differences.
#include "splat/sh.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "reference_renderer.h"

namespace gh::splat {
namespace {

Eigen::Vector3d RandomDirection(std::mt19937_64& rng) {
    std::normal_distribution<double> n(0, 1);
    return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

TEST(ShTest, BasisMatchesLegendreDefinition) {
    std::mt19937_64 rng(1);
    for (int trial = 0; trial < 200; ++trial) {
        const Eigen::Vector3d d = RandomDirection(rng);
        double basis[16];
        ShBasis<double>(3, d.data(), basis);
        for (int l = 0; l <= 3; ++l) {
            for (int m = -l; m <= l; ++m) {
                EXPECT_NEAR(basis[l * l + l + m], testing::RealSh(l, m, d), 1e-12) << l << " " << m;
            }
        }
    }
}

TEST(ShTest, ExplicitLowOrderValues) {
    const double d[3] = {0, 0, 1};
    double basis[16];
    ShBasis<double>(3, d, basis);
    EXPECT_DOUBLE_EQ(basis[0], 0.28209479177387814);
    EXPECT_DOUBLE_EQ(basis[2], 0.4886025119029199);       // C1 z
    EXPECT_DOUBLE_EQ(basis[6], 2 * 0.31539156525252005);  // C2 (2z² − x² − y²)
    EXPECT_DOUBLE_EQ(basis[12], 2 * 0.3731763325901154);  // C3 z (2z² − 3x² − 3y²)
    const double e[3] = {1, 0, 0};
    ShBasis<double>(3, e, basis);
    EXPECT_DOUBLE_EQ(basis[3], -0.4886025119029199);   // −C1 x
    EXPECT_DOUBLE_EQ(basis[8], 0.5462742152960396);    // C2 (x² − y²)
    EXPECT_DOUBLE_EQ(basis[15], -0.5900435899266435);  // C3 x (x² − 3y²)
}

TEST(ShTest, OrthonormalOnTheSphere) {
    // Fibonacci-sphere quadrature.
    const int n = 40000;
    double gram[16][16] = {};
    for (int i = 0; i < n; ++i) {
        const double z = 1 - (2 * i + 1.0) / n, r = std::sqrt(1 - z * z),
                     phi = i * M_PI * (3 - std::sqrt(5.0));
        const double d[3] = {r * std::cos(phi), r * std::sin(phi), z};
        double b[16];
        ShBasis<double>(3, d, b);
        for (int a = 0; a < 16; ++a) {
            for (int c = 0; c < 16; ++c) gram[a][c] += b[a] * b[c] * 4 * M_PI / n;
        }
    }
    for (int a = 0; a < 16; ++a) {
        for (int c = 0; c < 16; ++c) EXPECT_NEAR(gram[a][c], a == c ? 1.0 : 0.0, 1e-3) << a << " " << c;
    }
}

TEST(ShTest, EvalAndVjpMatchFiniteDifferences) {
    std::mt19937_64 rng(2);
    std::normal_distribution<double> n(0, 1);
    for (int degree = 0; degree <= 3; ++degree) {
        const int k = NumShCoeffs(degree);
        for (int trial = 0; trial < 20; ++trial) {
            std::vector<double> coeffs(k * 3);
            for (auto& c : coeffs) c = n(rng);
            const Eigen::Vector3d d = RandomDirection(rng);
            const double g_out[3] = {n(rng), n(rng), n(rng)};
            double out[3];
            EvalSh<double>(degree, coeffs.data(), d.data(), out);
            double basis[16];
            ShBasis<double>(degree, d.data(), basis);
            for (int c = 0; c < 3; ++c) {
                double sum = 0;
                for (int j = 0; j < k; ++j) sum += basis[j] * coeffs[j * 3 + c];
                EXPECT_NEAR(out[c], sum, 1e-12);
            }
            std::vector<double> g_coeffs(k * 3, 0.0);
            double g_dir[3] = {0, 0, 0};
            EvalShVjp<double>(degree, coeffs.data(), d.data(), g_out, g_coeffs.data(), g_dir);
            auto loss = [&](const double* dir, const double* co) {
                double o[3];
                EvalSh<double>(degree, co, dir, o);
                return o[0] * g_out[0] + o[1] * g_out[1] + o[2] * g_out[2];
            };
            const double h = 1e-6;
            for (int a = 0; a < 3; ++a) {
                Eigen::Vector3d p = d, m = d;
                p[a] += h;
                m[a] -= h;
                const double fd = (loss(p.data(), coeffs.data()) - loss(m.data(), coeffs.data())) / (2 * h);
                EXPECT_NEAR(g_dir[a], fd, 1e-7 * (1 + std::abs(fd))) << degree << " axis " << a;
            }
            for (int j = 0; j < k * 3; ++j) {
                std::vector<double> p = coeffs, m = coeffs;
                p[j] += h;
                m[j] -= h;
                const double fd = (loss(d.data(), p.data()) - loss(d.data(), m.data())) / (2 * h);
                EXPECT_NEAR(g_coeffs[j], fd, 1e-8);
            }
        }
    }
}

TEST(ShTest, FloatMatchesDouble) {
    std::mt19937_64 rng(3);
    const Eigen::Vector3d d = RandomDirection(rng);
    const Eigen::Vector3f df = d.cast<float>();
    double bd[16];
    float bf[16];
    ShBasis<double>(3, d.data(), bd);
    ShBasis<float>(3, df.data(), bf);
    for (int k = 0; k < 16; ++k) EXPECT_NEAR(bf[k], bd[k], 1e-6);
}

}  // namespace
}  // namespace gh::splat
