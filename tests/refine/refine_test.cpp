// SSIM and its gradient, the palette table, densify/prune keeping bindings, and the whole loop converging
// under the analytic prior and the photometric loss on tiny scenes.
#include "refine/refine.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "io/error.h"
#include "io/gaussian_ply.h"
#include "io/image.h"
#include "refine/analytic_guidance.h"
#include "refine/densify.h"
#include "refine/palette_guidance.h"
#include "refine/ssim.h"
#include "splat/gsrender.h"

namespace gh::refine {
namespace {

namespace fs = std::filesystem;

fs::path TempDir(const std::string& name) {
    fs::path d = fs::temp_directory_path() / ("gh_refine_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
}

// Direct SSIM in double: the 11×11 window summed explicitly (zero padding), per channel, then the mean.
double ReferenceSsim(const std::vector<double>& x, const std::vector<double>& y, int w, int h, int ch) {
    double g[11], gs = 0;
    for (int i = 0; i < 11; ++i) gs += g[i] = std::exp(-((i - 5) * (i - 5)) / 4.5);
    double total = 0;
    for (int c = 0; c < ch; ++c) {
        for (int py = 0; py < h; ++py) {
            for (int px = 0; px < w; ++px) {
                double mx = 0, my = 0, xx = 0, yy = 0, xy = 0;
                for (int dy = -5; dy <= 5; ++dy) {
                    for (int dx = -5; dx <= 5; ++dx) {
                        const int qx = px + dx, qy = py + dy;
                        if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                        const double wt = g[dx + 5] * g[dy + 5] / (gs * gs);
                        const double a = x[(qy * w + qx) * ch + c], b = y[(qy * w + qx) * ch + c];
                        mx += wt * a, my += wt * b, xx += wt * a * a, yy += wt * b * b, xy += wt * a * b;
                    }
                }
                const double c1 = 1e-4, c2 = 9e-4;
                total += (2 * mx * my + c1) * (2 * (xy - mx * my) + c2) /
                         ((mx * mx + my * my + c1) * (xx - mx * mx + yy - my * my + c2));
            }
        }
    }
    return total / (double(w) * h * ch);
}

TEST(Ssim, MatchesADirectWindowSumAndItsGradientMatchesFiniteDifferences) {
    const int w = 19, h = 14, ch = 3;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<double> x(w * h * ch), y(w * h * ch);
    for (size_t i = 0; i < x.size(); ++i) y[i] = u(rng), x[i] = 0.7 * y[i] + 0.3 * u(rng);
    std::vector<float> xf(x.begin(), x.end()), yf(y.begin(), y.end()), grad(x.size());
    Ssim ssim;
    const double s = ssim.Evaluate(xf.data(), yf.data(), w, h, ch, grad.data());
    EXPECT_NEAR(s, ReferenceSsim(x, y, w, h, ch), 1e-6);
    EXPECT_NEAR(ssim.Evaluate(yf.data(), yf.data(), w, h, ch, nullptr), 1.0, 1e-9);
    int checked = 0;
    for (size_t i = 0; i < x.size(); i += 7) {
        std::vector<double> xp = x, xm = x;
        const double e = 1e-5;
        xp[i] += e, xm[i] -= e;
        const double fd = (ReferenceSsim(xp, y, w, h, ch) - ReferenceSsim(xm, y, w, h, ch)) / (2 * e);
        ASSERT_NEAR(grad[i], fd, 1e-6 + 1e-3 * std::abs(fd)) << "element " << i;
        ++checked;
    }
    EXPECT_GT(checked, 100);
}

TEST(Palette, ColourWordsGarmentsAndCostumes) {
    const Palette p = PaletteFromText("a man in a red shirt and dark blue jeans");
    EXPECT_NEAR(p.part_colors[3].x(), 0.80f, 1e-6);  // torso red
    EXPECT_NEAR(p.part_colors[1].x(), 0.80f, 1e-6);  // arms too (a shirt has sleeves)
    EXPECT_NEAR(p.part_colors[4].z(), 0.40f, 1e-6);  // legs dark blue, not blue
    EXPECT_NEAR(p.part_colors[0].x(), 0.87f, 1e-6);  // head: the default skin
    const Palette s = PaletteFromText("Spiderman kicks");
    EXPECT_NEAR(s.part_colors[0].x(), 0.80f, 1e-6);
    EXPECT_NEAR(s.part_colors[5].z(), 0.75f, 1e-6);
    const Palette g = PaletteFromText("a woman in green");
    EXPECT_NEAR(g.part_colors[3].y(), 0.60f, 1e-6);
    EXPECT_NEAR(g.part_colors[0].x(), 0.87f, 1e-6);  // the outfit, not the face
    const Palette t = PaletteFromText("a person in a red tank top");
    EXPECT_NEAR(t.part_colors[3].x(), 0.80f, 1e-6);
    EXPECT_NEAR(t.part_colors[1].x(), 0.87f, 1e-6);  // bare arms
    EXPECT_EQ(PaletteFromText("someone jumps").matched.size(), 0u);
    const fs::path dir = TempDir("palette");
    std::ofstream(dir / "bad.json") << "{\"colors\": {\"red\": [2, 0, 0]}}";
    EXPECT_THROW(PaletteFromText("red", (dir / "bad.json").string()), InputError);
    fs::remove_all(dir);
}

// A small triangle strip with Gaussians bound to it.
BodySurface Strip() {
    BodySurface s;
    s.vertices.resize(4, 3);
    s.vertices << 0, 0, 0, 1, 0, 0, 0, 1, 0, 1, 1, 0.2;
    s.faces.resize(2, 3);
    s.faces << 0, 1, 2, 1, 3, 2;
    return s;
}

TEST(Densify, ClonesSplitsPrunesAndKeepsEveryGaussianBound) {
    const BodySurface surface = Strip();
    io::GaussianCloud c;
    c.Resize(4, 1);
    std::mt19937_64 rng(1);
    for (int i = 0; i < 4; ++i) {
        c.binding.part.push_back(static_cast<uint8_t>(i));
        c.binding.face.push_back(i % 2);
        c.binding.b0.push_back(0.3f);
        c.binding.b1.push_back(0.3f);
        c.binding.offset.push_back(0.01f);
        const Eigen::Vector3d p = BoundPosition(surface, i % 2, 0.3f, 0.3f, 0.01f);
        for (int k = 0; k < 3; ++k) c.means[3 * i + k] = static_cast<float>(p[k]);
        c.opacities[i] = i == 3 ? -5.0f : 1.0f;  // the last one transparent (0.7 %)
        for (int k = 0; k < 3; ++k) c.log_scales[3 * i + k] = std::log(i == 1 ? 0.05f : 0.001f);
        c.sh[i * 4 * 3] = static_cast<float>(i);
    }
    c.extras.SetColumn("tag", io::PlyType::kInt32, std::vector<int32_t>{10, 11, 12, 13});
    DensifyOptions o;
    o.max_fraction = 1;
    // 0: small + high gradient → clone; 1: large + high → split; 2: low gradient; 3: transparent → pruned.
    const std::vector<double> grad = {1e-3, 1e-3, 1e-5, 1e-3};
    std::vector<uint8_t> keep;
    int64_t appended = 0;
    const DensifyReport r = Densify(o, false, grad, /*extent=*/1.0, &surface, 7, &c, &keep, &appended);
    EXPECT_EQ(r.cloned, 2);  // 0 and the transparent 3 (cloned, then the original pruned)
    EXPECT_EQ(r.split, 1);
    EXPECT_EQ(keep, (std::vector<uint8_t>{1, 0, 1, 0}));
    EXPECT_EQ(appended, 4);  // two clones + two halves
    ASSERT_EQ(c.size(), 6);
    EXPECT_EQ(c.extras.Column<int32_t>("tag"), (std::vector<int32_t>{10, 12, 10, 13, 11, 11}));
    for (int64_t i = 0; i < c.size(); ++i) {
        const Eigen::Vector3d p(c.means[3 * i], c.means[3 * i + 1], c.means[3 * i + 2]);
        const Eigen::Vector3d q =
            BoundPosition(surface, c.binding.face[i], c.binding.b0[i], c.binding.b1[i], c.binding.offset[i]);
        EXPECT_LT((p - q).norm(), 1e-5) << "Gaussian " << i << " is not where its binding puts it";
    }
    EXPECT_NEAR(std::exp(c.log_scales[3 * 4]), 0.05 / 1.6, 1e-6);  // halves shrink by 1.6
    EXPECT_EQ(c.binding.part[4], 1);
    // Prune-only: a scale above prune_scale × extent goes.
    std::vector<uint8_t> keep2;
    int64_t appended2 = 0;
    o.prune_scale = 0.02;
    Densify(o, true, {}, 1.0, &surface, 7, &c, &keep2, &appended2);
    EXPECT_EQ(appended2, 0);
    EXPECT_EQ(c.size(), 3);  // the transparent clone of 3 and both halves (scale 0.031 > 0.02) go
}

// A tiny scene: 60 Gaussians in a slab, colour from a reference, seen by 64² cameras.
io::GaussianCloud Slab(uint64_t seed, bool random_colours) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-0.5, 0.5), c01(0, 1);
    io::GaussianCloud c;
    c.Resize(60, 0);
    std::mt19937_64 geo(99);  // the same geometry for every seed
    for (int i = 0; i < 60; ++i) {
        for (int k = 0; k < 3; ++k)
            c.means[3 * i + k] = static_cast<float>(std::uniform_real_distribution<double>(-0.5, 0.5)(geo) *
                                                    (k == 2 ? 0.2 : 1));
        for (int k = 0; k < 3; ++k) c.log_scales[3 * i + k] = std::log(0.12f);
        c.opacities[i] = 1.5f;
        const double base[] = {0.2 + 0.6 * (i % 3 == 0), 0.3 + 0.4 * (i % 2), 0.8 - 0.5 * (i % 5 == 0)};
        for (int k = 0; k < 3; ++k) {
            const double v = random_colours ? c01(rng) : base[k];
            c.sh[3 * i + k] = static_cast<float>((v - 0.5) / io::kShC0);
        }
    }
    return c;
}

SdsrefineOptions TinyRun(const fs::path& dir) {
    SdsrefineOptions o;
    o.input = (dir / "init.ply").string();
    o.output = (dir / "out.ply").string();
    o.size = 64;
    o.views = 4;
    o.cameras.mode = CameraMode::kRandom;
    o.cameras.distance_min = 2.5;
    o.cameras.distance_max = 3.0;
    o.log_every = 0;
    return o;
}

TEST(SdsrefineLoop, AnalyticPriorConvergesToItsMode) {
    const fs::path dir = TempDir("analytic");
    io::WriteGaussianPly((dir / "init.ply").string(), Slab(1, true));
    io::WriteGaussianPly((dir / "ref.ply").string(), Slab(0, false));
    SdsrefineOptions o = TinyRun(dir);
    o.guide = GuideKind::kAnalytic;
    o.prompt = "a slab";
    o.references = {(dir / "ref.ply").string()};
    o.iterations = 300;
    o.sds.guidance_scale = 7.5;
    const SdsrefineResult r = RunSdsrefine(o);
    EXPECT_GE(r.final_psnr, 30.0);
    // The output keeps the input's layout and says what made it.
    const io::GaussianCloud out = io::ReadGaussianPly(o.output);
    EXPECT_EQ(out.size(), 60);
    EXPECT_NE(std::find(out.comments.begin(), out.comments.end(), "sdsrefine iteration 300 guide analytic"),
              out.comments.end());
    fs::remove_all(dir);
}

TEST(SdsrefineLoop, PhotometricRecoversAColouredSetFromItsRenders) {
    const fs::path dir = TempDir("photometric");
    const io::GaussianCloud truth = Slab(0, false);
    io::WriteGaussianPly((dir / "truth.ply").string(), truth);
    io::WriteGaussianPly((dir / "init.ply").string(), Slab(2, true));
    splat::GsrenderOptions g;
    g.input = (dir / "truth.ply").string();
    g.output_dir = (dir / "targets").string();
    g.orbit = 12;
    g.width = g.height = 64;
    g.radius = 3;
    g.write_png = false;
    splat::RunGsrender(g);
    SdsrefineOptions o = TinyRun(dir);
    o.guide = GuideKind::kPhotometric;
    o.targets_dir = (dir / "targets").string();
    o.iterations = 300;
    const SdsrefineResult r = RunSdsrefine(o);
    EXPECT_GE(r.final_psnr, 35.0);
    fs::remove_all(dir);
}

TEST(SdsrefineLoop, BadInputsNameTheProblem) {
    const fs::path dir = TempDir("bad");
    io::WriteGaussianPly((dir / "init.ply").string(), Slab(1, true));
    SdsrefineOptions o = TinyRun(dir);
    o.guide = GuideKind::kPalette;
    EXPECT_THROW(RunSdsrefine(o), UsageError);  // no prompt
    o.prompt = "a red shirt";
    try {
        RunSdsrefine(o);  // the slab has no part labels
        FAIL();
    } catch (const InputError& e) {
        EXPECT_NE(std::string(e.what()).find("property 'part'"), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(o.output));
    o.guide = GuideKind::kRemote;
    o.server = "http://127.0.0.1:9";
    EXPECT_THROW(RunSdsrefine(o), Error);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace gh::refine
