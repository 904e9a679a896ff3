// The focal depth loss (seed 001 Eq. 4–8): the Pearson terms and their gradient against a double reference
// and central differences, the Embree depth against analytic planes and a sphere and against the splat ED of
// dense surface Gaussians, the masks on the default body, and LoadBoundMesh's two routes and its errors.
#include "refine/focal_depth.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>

#include "body/body_gaussians.h"
#include "body/mesh_io.h"
#include "body/pose_io.h"
#include "body/smpl2gs.h"
#include "io/error.h"
#include "io/npz.h"
#include "splat/rasterize.h"

namespace gh::refine {
namespace {

namespace fs = std::filesystem;

const std::string kModelPath = std::string(GH_DATA_DIR) + "/body/anny_smpl.npz";

const body::BodyModel& DefaultModel() {
    static const body::BodyModel model = body::LoadBodyModel(kModelPath);
    return model;
}

// Arms hanging (shoulders lowered 75° from the T-pose, DESIGN §3's relaxed pose), a little elbow bend.
body::BodyPose ArmsDownPose() {
    body::BodyPose pose;
    pose.axis_angle[16 * 3 + 2] = -1.31;  // left shoulder about +Z: +X arm turns toward −Y
    pose.axis_angle[17 * 3 + 2] = 1.31;
    pose.axis_angle[18 * 3 + 1] = -0.1;
    pose.axis_angle[19 * 3 + 1] = 0.1;
    return pose;
}

body::RowMatrixX3d CenteredVertices(const body::BodyModel& model, const body::BodyPose& pose) {
    const body::PosedBody posed = body::PoseBody(model, pose);
    const Eigen::RowVector3d mean = posed.vertices.colwise().mean();
    return posed.vertices.rowwise() - mean;
}

fs::path TempDir(const std::string& name) {
    fs::path dir = fs::temp_directory_path() / ("gh_focal_depth_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    return dir;
}

// Identity pose: the camera at the origin looks along world +z.
splat::Camera AxisCamera(int w, int h, double f) {
    splat::Camera cam;
    cam.width = w;
    cam.height = h;
    cam.fx = cam.fy = f;
    cam.cx = w / 2.0;
    cam.cy = h / 2.0;
    return cam;
}

// A mesh from explicit vertices/faces; `hand_faces` of them labelled hand (all corners), the rest main body.
BoundMesh MakeMesh(const body::RowMatrixX3d& v, const body::RowMatrixX3i& f,
                   const std::vector<int>& hand_faces) {
    BoundMesh m;
    m.source = "test mesh";
    m.vertices = v;
    m.faces = f;
    m.part_labels.assign(v.rows(), body::kTorso);
    m.sub_labels.assign(v.rows(), body::kNoSub);
    for (int face : hand_faces) {
        for (int k = 0; k < 3; ++k) m.sub_labels[f(face, k)] = body::kLeftHand;
    }
    m.face_region = FaceRegions(m.faces, m.sub_labels);
    return m;
}

// ---- Pearson ----

// Independent reference: single-pass raw sums in long double, r = (nΣtp − ΣtΣp)/√((nΣt² − (Σt)²)(nΣp² −
// (Σp)²)).
long double ReferenceLoss(const std::vector<double>& t, const std::vector<double>& p) {
    long double n = t.size(), st = 0, sp = 0, stt = 0, spp = 0, stp = 0;
    for (size_t i = 0; i < t.size(); ++i) {
        st += t[i], sp += p[i], stt += t[i] * t[i], spp += p[i] * p[i], stp += t[i] * p[i];
    }
    const long double r = (n * stp - st * sp) / std::sqrt((n * stt - st * st) * (n * spp - sp * sp));
    return 0.5L * (1 - r);
}

struct PearsonCase {
    std::vector<float> target, pred, grad;
    std::vector<int32_t> idx;
};

// 2000 "pixels" of depths around 2 m, a mask of 700 of them, pred = a noisy affine map of the target.
PearsonCase MakeCase(uint64_t seed) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> n01;
    PearsonCase c;
    const int npix = 2000;
    for (int i = 0; i < npix; ++i) {
        const double t = 2.0 + 0.1 * n01(rng);
        c.target.push_back(static_cast<float>(t));
        c.pred.push_back(static_cast<float>(1.5 + 0.8 * (t - 2) + 0.05 * n01(rng)));
    }
    for (int i = 0; i < npix; ++i) {
        if (rng() % 20 < 7) c.idx.push_back(i);
    }
    c.grad.assign(npix, 0.f);
    return c;
}

TEST(PearsonDepthLoss, MatchesALongDoubleReference) {
    PearsonCase c = MakeCase(1);
    std::vector<double> t, p;
    for (int32_t i : c.idx) t.push_back(c.target[i]), p.push_back(c.pred[i]);
    const PearsonTerm term =
        PearsonDepthLoss(c.target.data(), c.pred.data(), c.idx.data(), c.idx.size(), {}, 1.0, nullptr);
    ASSERT_TRUE(term.active);
    EXPECT_EQ(term.pixels, static_cast<int64_t>(c.idx.size()));
    EXPECT_NEAR(term.loss, static_cast<double>(ReferenceLoss(t, p)), 1e-12);
    EXPECT_NEAR(term.pearson, 1 - 2 * term.loss, 1e-15);
    EXPECT_GT(term.pearson, 0.8);
}

TEST(PearsonDepthLoss, GradientMatchesCentralDifferences) {
    PearsonCase c = MakeCase(2);
    const double weight = 3.0;
    // Start from a non-zero buffer: the gradient is accumulated.
    for (size_t i = 0; i < c.grad.size(); ++i) c.grad[i] = 0.25f;
    PearsonDepthLoss(c.target.data(), c.pred.data(), c.idx.data(), c.idx.size(), {}, weight, c.grad.data());
    // h = 2⁻¹⁰: pred ± h is exact in float for depths in [1, 2), so the difference sees only the loss.
    const float h = 1.0f / 1024;
    double max_err = 0, max_g = 0;
    std::vector<float> pred = c.pred;
    for (int32_t i : c.idx) {
        const float keep = pred[i];
        pred[i] = keep + h;
        const double lp =
            PearsonDepthLoss(c.target.data(), pred.data(), c.idx.data(), c.idx.size(), {}, 1, nullptr).loss;
        pred[i] = keep - h;
        const double lm =
            PearsonDepthLoss(c.target.data(), pred.data(), c.idx.data(), c.idx.size(), {}, 1, nullptr).loss;
        pred[i] = keep;
        const double fd = weight * (lp - lm) / (2.0 * (static_cast<double>(keep + h) - keep));
        max_err = std::max(max_err, std::abs(fd - (c.grad[i] - 0.25)));
        max_g = std::max(max_g, std::abs(fd));
    }
    EXPECT_GT(max_g, 1e-4);
    EXPECT_LT(max_err, 2e-3 * max_g) << "max |∂L/∂p| " << max_g;
    // Pixels outside the mask are untouched.
    for (size_t i = 0; i < c.grad.size(); ++i) {
        if (!std::binary_search(c.idx.begin(), c.idx.end(), static_cast<int32_t>(i))) {
            ASSERT_EQ(c.grad[i], 0.25f);
        }
    }
}

TEST(PearsonDepthLoss, GradientMatchesTheDoubleReferenceDerivative) {
    // The reference's own central difference in long double (h = 1e-6) against our analytic gradient.
    PearsonCase c = MakeCase(3);
    PearsonDepthLoss(c.target.data(), c.pred.data(), c.idx.data(), c.idx.size(), {}, 1.0, c.grad.data());
    std::vector<double> t, p;
    for (int32_t i : c.idx) t.push_back(c.target[i]), p.push_back(c.pred[i]);
    double max_err = 0, max_g = 0;
    for (size_t k = 0; k < p.size(); k += 7) {
        std::vector<double> pp = p, pm = p;
        pp[k] += 1e-6, pm[k] -= 1e-6;
        const double fd = static_cast<double>((ReferenceLoss(t, pp) - ReferenceLoss(t, pm)) / 2e-6L);
        max_err = std::max(max_err, std::abs(fd - c.grad[c.idx[k]]));
        max_g = std::max(max_g, std::abs(fd));
    }
    EXPECT_LT(max_err, 1e-5 * max_g + 1e-9);
}

TEST(PearsonDepthLoss, AffineImageOfTheTargetHasZeroLossAndGradient) {
    PearsonCase c = MakeCase(4);
    for (size_t i = 0; i < c.pred.size(); ++i) c.pred[i] = 0.5f * c.target[i] + 1.0f;
    const PearsonTerm term =
        PearsonDepthLoss(c.target.data(), c.pred.data(), c.idx.data(), c.idx.size(), {}, 1.0, c.grad.data());
    ASSERT_TRUE(term.active);
    EXPECT_NEAR(term.loss, 0, 1e-7);
    for (float g : c.grad) EXPECT_NEAR(g, 0, 1e-5);
}

TEST(PearsonDepthLoss, EmptySmallAndConstantMasksAreInactive) {
    PearsonCase c = MakeCase(5);
    auto expect_inactive = [&](const PearsonTerm& term) {
        EXPECT_FALSE(term.active);
        EXPECT_EQ(term.loss, 0.0);
        for (float g : c.grad) ASSERT_EQ(g, 0.f);
    };
    FocalDepthOptions o;
    expect_inactive(PearsonDepthLoss(c.target.data(), c.pred.data(), c.idx.data(), 0, o, 1, c.grad.data()));
    expect_inactive(PearsonDepthLoss(c.target.data(), c.pred.data(), c.idx.data(), o.min_pixels - 1, o, 1,
                                     c.grad.data()));
    std::vector<float> flat(c.target.size(), 2.5f);
    expect_inactive(
        PearsonDepthLoss(flat.data(), c.pred.data(), c.idx.data(), c.idx.size(), o, 1, c.grad.data()));
    expect_inactive(
        PearsonDepthLoss(c.target.data(), flat.data(), c.idx.data(), c.idx.size(), o, 1, c.grad.data()));
    EXPECT_TRUE(
        PearsonDepthLoss(c.target.data(), c.pred.data(), c.idx.data(), o.min_pixels, o, 1, nullptr).active);
}

TEST(FocalDepthLoss, HandTermUsesTheWholeBodyDepthOnTheHandMaskAndSumsWithLambda) {
    // 20×20 synthetic view: the hand-only render covers a 6×6 block, the body hides two of its rows (there
    // the target is the body's depth, not the hand's); main-body region elsewhere.
    MeshDepthImages mesh;
    mesh.width = mesh.height = 20;
    const int n = 400;
    mesh.body.assign(n, 0.f);
    mesh.hands.assign(n, 0.f);
    mesh.region.assign(n, kNoHit);
    std::mt19937_64 rng(7);
    std::uniform_real_distribution<float> u(1.8f, 2.2f);
    std::vector<int32_t> hand_idx, main_idx;
    for (int y = 2; y < 18; ++y) {
        for (int x = 2; x < 18; ++x) {
            const int p = y * 20 + x;
            mesh.body[p] = u(rng);
            mesh.region[p] = uint8_t(MeshRegion::kMain);
            if (x >= 5 && x < 11 && y >= 5 && y < 11) {
                mesh.hands[p] =
                    y < 7 ? mesh.body[p] + 0.1f : mesh.body[p];  // hidden rows: hand behind the body
                if (y >= 7) mesh.region[p] = uint8_t(MeshRegion::kHand);
                hand_idx.push_back(p);
            }
            if (mesh.region[p] == uint8_t(MeshRegion::kMain)) main_idx.push_back(p);
        }
    }
    mesh.region[3 * 20 + 3] = uint8_t(MeshRegion::kFace);  // neither mask
    main_idx.erase(std::find(main_idx.begin(), main_idx.end(), 3 * 20 + 3));
    std::vector<float> ed(n);
    for (int p = 0; p < n; ++p) ed[p] = 1.0f + 0.5f * mesh.body[p] + 0.02f * (u(rng) - 2.f);
    FocalDepthOptions o;
    o.lambda_main = 0.3;
    FocalDepthWorkspace ws;
    std::vector<float> grad(n, 0.f);
    const FocalDepthTerms terms = FocalDepthLoss(mesh, ed.data(), o, 2.0, grad.data(), &ws);
    EXPECT_EQ(ws.hand_pixels, hand_idx);
    EXPECT_EQ(ws.main_pixels, main_idx);
    const PearsonTerm h =
        PearsonDepthLoss(mesh.body.data(), ed.data(), hand_idx.data(), hand_idx.size(), o, 1, nullptr);
    const PearsonTerm m =
        PearsonDepthLoss(mesh.body.data(), ed.data(), main_idx.data(), main_idx.size(), o, 1, nullptr);
    EXPECT_EQ(terms.hand.loss, h.loss);
    EXPECT_EQ(terms.main.loss, m.loss);
    EXPECT_DOUBLE_EQ(terms.total, h.loss + 0.3 * m.loss);
    // Central differences of weight·L_fd.
    const float step = 1.0f / 16384;  // exact in float around 2; small for a 36-pixel mask's curvature
    for (int p : {5 * 20 + 5, 8 * 20 + 9, 12 * 20 + 14, 3 * 20 + 3, 0}) {
        std::vector<float> e = ed;
        e[p] += step;
        const double lp = FocalDepthLoss(mesh, e.data(), o, 1, nullptr, &ws).total;
        e[p] = ed[p] - step;
        const double lm = FocalDepthLoss(mesh, e.data(), o, 1, nullptr, &ws).total;
        EXPECT_NEAR(grad[p], 2.0 * (lp - lm) / (2 * step), 2e-4 * std::abs(grad[p]) + 1e-7) << p;
    }
    EXPECT_EQ(grad[0], 0.f);
    EXPECT_EQ(grad[3 * 20 + 3], 0.f);  // the face pixel is in no mask
}

// ---- Embree depth ----

TEST(MeshDepthRenderer, TiltedPlaneHasTheAnalyticDepthAtPixelCentres) {
    // The plane z = 3 + 0.5 x over x, y ∈ [−2, 2]: the ray (x_n t, y_n t, t) hits it at t = 3 / (1 − 0.5
    // x_n), x_n = (i + 0.5 − cx) / fx; a half-pixel slip would move the depth by ≈ 1e-2 at fx = 60. Two
    // triangles with their own corners (so that the labels of one do not outvote the other's).
    body::RowMatrixX3d v(6, 3);
    v << -2, -2, 2, 2, -2, 4, 2, 2, 4, -2, -2, 2, 2, 2, 4, -2, 2, 2;
    body::RowMatrixX3i f(2, 3);
    f << 0, 1, 2, 3, 4, 5;
    const BoundMesh mesh = MakeMesh(v, f, {1});  // face 1 (the y > x side) is "hand"
    const MeshDepthRenderer renderer(mesh);
    EXPECT_EQ(renderer.num_hand_faces(), 1);
    EXPECT_EQ(renderer.num_main_faces(), 1);
    const splat::Camera cam = AxisCamera(64, 48, 60);
    MeshDepthImages out;
    renderer.Render(cam, &out, /*main_render=*/true);
    ASSERT_EQ(out.body.size(), 64u * 48);
    int hits = 0;
    for (int y = 0; y < 48; ++y) {
        for (int x = 0; x < 64; ++x) {
            const double xn = (x + 0.5 - cam.cx) / cam.fx, yn = (y + 0.5 - cam.cy) / cam.fy;
            const double t = 3 / (1 - 0.5 * xn);
            const double px = xn * t, py = yn * t;
            const size_t p = static_cast<size_t>(y) * 64 + x;
            if (std::abs(px) > 1.98 || std::abs(py) > 1.98) continue;  // off the square (or on its rim)
            ++hits;
            ASSERT_NEAR(out.body[p], t, 2e-6 * t) << x << "," << y;
            // Face 1 holds the points with y > x (corners 0, 2, 3).
            if (std::abs(px - py) < 1e-2) continue;
            const bool hand = py > px;
            EXPECT_EQ(out.region[p], uint8_t(hand ? MeshRegion::kHand : MeshRegion::kMain)) << x << "," << y;
            EXPECT_EQ(out.hands[p], hand ? out.body[p] : 0.f);
            EXPECT_EQ(out.main[p], hand ? 0.f : out.body[p]);
        }
    }
    EXPECT_GT(hits, 1000);
}

TEST(MeshDepthRenderer, MissesAreZeroAndNearHitsIgnored) {
    body::RowMatrixX3d v(3, 3);
    v << -0.1, -0.1, 0.1, 0.1, -0.1, 0.1, 0, 0.1, 0.1;  // in front of the camera but nearer than 0.2
    body::RowMatrixX3i f(1, 3);
    f << 0, 1, 2;
    const MeshDepthRenderer renderer(MakeMesh(v, f, {}));
    MeshDepthImages out;
    renderer.Render(AxisCamera(16, 16, 20), &out);
    for (float d : out.body) EXPECT_EQ(d, 0.f);
    for (uint8_t r : out.region) EXPECT_EQ(r, kNoHit);
    EXPECT_TRUE(out.main.empty());
    renderer.Render(AxisCamera(16, 16, 20), &out, false, 0.05f);
    EXPECT_NEAR(out.body[8 * 16 + 8], 0.1f, 1e-6);
}

// A UV sphere: `rings` latitude bands × `segments` longitudes.
BoundMesh UvSphere(double radius, int rings, int segments) {
    std::vector<Eigen::Vector3d> pts;
    pts.push_back({0, radius, 0});
    for (int i = 1; i < rings; ++i) {
        const double th = M_PI * i / rings;
        for (int j = 0; j < segments; ++j) {
            const double ph = 2 * M_PI * j / segments;
            pts.push_back(radius * Eigen::Vector3d(std::sin(th) * std::cos(ph), std::cos(th),
                                                   std::sin(th) * std::sin(ph)));
        }
    }
    pts.push_back({0, -radius, 0});
    std::vector<Eigen::Vector3i> tris;
    auto id = [&](int ring, int j) { return 1 + (ring - 1) * segments + (j % segments); };
    for (int j = 0; j < segments; ++j) tris.push_back({0, id(1, j + 1), id(1, j)});
    for (int i = 1; i + 1 < rings; ++i) {
        for (int j = 0; j < segments; ++j) {
            tris.push_back({id(i, j), id(i, j + 1), id(i + 1, j)});
            tris.push_back({id(i, j + 1), id(i + 1, j + 1), id(i + 1, j)});
        }
    }
    const int south = static_cast<int>(pts.size()) - 1;
    for (int j = 0; j < segments; ++j) tris.push_back({south, id(rings - 1, j), id(rings - 1, j + 1)});
    body::RowMatrixX3d v(pts.size(), 3);
    for (size_t i = 0; i < pts.size(); ++i) v.row(i) = pts[i].transpose();
    body::RowMatrixX3i f(tris.size(), 3);
    for (size_t i = 0; i < tris.size(); ++i) f.row(i) = tris[i].transpose();
    return MakeMesh(v, f, {});
}

TEST(MeshDepthRenderer, SphereFromAnOrbitCameraMatchesTheRaySphereDepth) {
    // Radius 0.5 at (0.1, 0.2, −0.1), seen from an orbit camera (rotation and translation both non-trivial):
    // camera-space z of the first ray-sphere hit; the 64×128 tessellation lies inside the sphere.
    const Eigen::Vector3d c(0.1, 0.2, -0.1);
    BoundMesh mesh = UvSphere(0.5, 64, 128);
    mesh.vertices.rowwise() += c.transpose();
    const MeshDepthRenderer renderer(mesh);
    const splat::Camera cam = splat::OrbitCamera(35, 20, 2.5, c + Eigen::Vector3d(0.05, 0, 0), 45, 96, 80);
    MeshDepthImages out;
    renderer.Render(cam, &out);
    const Eigen::Matrix3d R = cam.rotation();
    const Eigen::Vector3d o = cam.center();
    int inside = 0, outside = 0;
    for (int y = 0; y < cam.height; ++y) {
        for (int x = 0; x < cam.width; ++x) {
            const Eigen::Vector3d d =
                R.transpose() * Eigen::Vector3d((x + 0.5 - cam.cx) / cam.fx, (y + 0.5 - cam.cy) / cam.fy, 1);
            // |o + t d − c|² = r²  →  a t² + 2 b t + k = 0
            const double a = d.squaredNorm(), b = d.dot(o - c), k = (o - c).squaredNorm() - 0.25;
            const double disc = b * b - a * k;
            const double miss =
                std::sqrt(std::max(0.0, (o - c).squaredNorm() - b * b / a));  // closest approach
            const float got = out.body[static_cast<size_t>(y) * cam.width + x];
            if (miss < 0.45) {
                const double t = (-b - std::sqrt(disc)) / a;  // camera z, since d's camera z is 1
                ASSERT_GE(got, t - 1e-5) << x << "," << y;
                ASSERT_LE(got, t + 1.5e-3) << x << "," << y;  // ≤ 0.3 mm radially, more at grazing rays
                ++inside;
            } else if (miss > 0.51) {
                ASSERT_EQ(got, 0.f) << x << "," << y;
                ++outside;
            }
        }
    }
    EXPECT_GT(inside, 800);
    EXPECT_GT(outside, 1000);
}

// Dense, nearly opaque Gaussians on the plane z = 3 + a·y (2 mm grid, σ 2.5 mm), the mesh of the same plane.
double MeanPlaneDepthDifference(double a) {
    io::GaussianCloud cloud;
    std::vector<float> means;
    for (int i = -300; i <= 300; ++i) {
        for (int j = -300; j <= 300; ++j)
            means.insert(means.end(), {0.002f * i, 0.002f * j, float(3 + a * 0.002 * j)});
    }
    cloud.Resize(static_cast<int64_t>(means.size() / 3), 0);
    cloud.means = means;
    std::fill(cloud.log_scales.begin(), cloud.log_scales.end(), std::log(0.0025f));
    std::fill(cloud.opacities.begin(), cloud.opacities.end(), std::log(0.95f / 0.05f));
    body::RowMatrixX3d v(4, 3);
    v << -1, -1, 3 - a, 1, -1, 3 - a, 1, 1, 3 + a, -1, 1, 3 + a;
    body::RowMatrixX3i f(2, 3);
    f << 0, 1, 2, 0, 2, 3;
    const MeshDepthRenderer renderer(MakeMesh(v, f, {}));
    const splat::Camera cam = AxisCamera(64, 64, 100);
    MeshDepthImages mdi;
    renderer.Render(cam, &mdi);
    const splat::RenderOutput out = splat::Render(splat::ViewOf(cloud), cam, {});
    double sum = 0;
    int n = 0;
    for (int y = 16; y < 48; ++y) {
        for (int x = 16; x < 48; ++x, ++n) sum += out.depth_expected[y * 64 + x] - mdi.body[y * 64 + x];
    }
    return sum / n;
}

TEST(MeshDepthRenderer, SplatExpectedDepthOfAPlaneHasNoPixelShift) {
    // Facing the camera the two agree exactly. Tilted, ED comes out nearer than the surface (the dense splats
    // are composited in depth order over their ≈ 1-pixel low-pass footprint: here −23 mm at 30 mm pixels and
    // a tilt of 0.5); the same for +a and −a, where a shift of the pixel grid by δ would add ±δ·a·(30 mm).
    EXPECT_NEAR(MeanPlaneDepthDifference(0.0), 0, 1e-5);
    const double up = MeanPlaneDepthDifference(0.5), down = MeanPlaneDepthDifference(-0.5);
    EXPECT_LT(up, -1e-3);
    EXPECT_NEAR(up, down, 1e-4);  // |δ| < 0.01 pixel
}

TEST(MeshDepthRenderer, AgreesWithTheSplatExpectedDepthOfDenseSurfaceGaussians) {
    // 400K small isotropic, nearly opaque Gaussians on the default body's surface (≈ 2 mm apart, σ 2.5 mm):
    // their ED must be the mesh depth to a few mm inside the silhouette where the surface faces the camera
    // within 45° (more tilted surfaces come out nearer by about tilt × the 3 mm pixel, as the plane test
    // shows).
    const body::BodyModel& model = DefaultModel();
    const BoundMesh mesh = MakeBoundMesh(model, CenteredVertices(model, ArmsDownPose()), "default body");
    body::BodyGaussianOptions go;
    go.mode = body::GaussianMode::kSurface;
    go.count = 400000;
    go.knn = 1;
    io::GaussianCloud cloud = body::BodyToGaussians(model, mesh.vertices, go);
    for (int64_t i = 0; i < cloud.size(); ++i) {
        for (int k = 0; k < 3; ++k) cloud.log_scales[3 * i + k] = std::log(0.0025f);
        cloud.opacities[i] = std::log(0.95f / 0.05f);
    }
    const MeshDepthRenderer renderer(mesh);
    for (double azimuth : {0.0, 120.0}) {
        const splat::Camera cam =
            splat::OrbitCamera(azimuth, 10, 2.2, Eigen::Vector3d(0, 0.1, 0), 40, 384, 384);
        MeshDepthImages mdi;
        renderer.Render(cam, &mdi);
        const splat::RenderOutput out = splat::Render(splat::ViewOf(cloud), cam, {});
        const int W = cam.width, H = cam.height;
        std::vector<double> err, facing;  // facing: within 14° of the view direction
        double signed_sum = 0;
        for (int y = 2; y < H - 2; ++y) {
            for (int x = 2; x < W - 2; ++x) {
                // Interior: the 5×5 neighbourhood all hits and varies by < 3 cm (no silhouette or fold
                // nearby).
                float lo = INFINITY, hi = 0;
                for (int dy = -2; dy <= 2; ++dy) {
                    for (int dx = -2; dx <= 2; ++dx) {
                        const float d = mdi.body[(y + dy) * W + x + dx];
                        lo = std::min(lo, d), hi = std::max(hi, d);
                    }
                }
                if (lo <= 0 || hi - lo > 0.03f) continue;
                const float* d = mdi.body.data() + y * W + x;
                const double pixel = d[0] / cam.fx;  // metres per pixel at that depth
                const double tilt = std::hypot(d[1] - d[-1], d[W] - d[-W]) / (2 * pixel);
                if (tilt > 1) continue;
                const double e = out.depth_expected[y * W + x] - d[0];
                err.push_back(std::abs(e));
                signed_sum += e;
                if (tilt < 0.25) facing.push_back(std::abs(e));
            }
        }
        ASSERT_GT(err.size(), 10000u) << azimuth;
        std::sort(err.begin(), err.end());
        const double median = err[err.size() / 2], p95 = err[err.size() * 95 / 100];
        std::sort(facing.begin(), facing.end());
        ASSERT_GT(facing.size(), 500u) << azimuth;
        const double facing_median = facing[facing.size() / 2];
        std::printf(
            "azimuth %.0f: %zu pixels, ED − mesh mean %.2f mm, |·| median %.2f mm, 95%% %.2f mm; "
            "%zu facing pixels: median %.2f mm\n",
            azimuth, err.size(), 1e3 * signed_sum / err.size(), 1e3 * median, 1e3 * p95, facing.size(),
            1e3 * facing_median);
        EXPECT_LT(median, 3.5e-3) << azimuth;
        EXPECT_LT(p95, 8e-3) << azimuth;
        EXPECT_LT(facing_median, 1.5e-3) << azimuth;
    }
}

// ---- Masks on the default body ----

TEST(FocalDepthMasks, FrontalDefaultBodyHasHandsAndExcludesTheFaceFromTheMainBody) {
    const body::BodyModel& model = DefaultModel();
    const BoundMesh mesh = MakeBoundMesh(model, CenteredVertices(model, ArmsDownPose()), "default body");
    const MeshDepthRenderer renderer(mesh);
    EXPECT_GT(renderer.num_hand_faces(), 1000);
    const splat::Camera cam = splat::OrbitCamera(0, 0, 2.6, Eigen::Vector3d::Zero(), 50, 256, 256);
    MeshDepthImages mdi;
    renderer.Render(cam, &mdi, /*main_render=*/true);
    std::vector<int32_t> hand, main;
    FocalDepthMasks(mdi, &hand, &main);
    EXPECT_GT(hand.size(), 100u);
    int64_t body = 0, visible_hand = 0, face = 0;
    for (size_t p = 0; p < mdi.body.size(); ++p) {
        ASSERT_EQ(mdi.body[p] > 0, mdi.region[p] != kNoHit);
        if (mdi.body[p] > 0) ++body;
        if (mdi.region[p] == uint8_t(MeshRegion::kHand)) {
            ++visible_hand;
            ASSERT_EQ(mdi.hands[p], mdi.body[p]);  // a visible hand pixel: the hand-only render agrees
        }
        if (mdi.region[p] == uint8_t(MeshRegion::kFace)) ++face;
        if (mdi.hands[p] > 0) {
            ASSERT_LE(mdi.body[p], mdi.hands[p]);
        }
        if (mdi.main[p] > 0) {
            ASSERT_LE(mdi.body[p], mdi.main[p]);
        }
    }
    EXPECT_EQ(body, static_cast<int64_t>(main.size()) + visible_hand + face);
    EXPECT_GT(visible_hand, 100);
    EXPECT_GT(face, 200);
    // The nose tip (the frontmost face vertex): a face pixel, outside the main mask, although the main-only
    // render sees something there (the inside of the head through the hole the face leaves).
    Eigen::Index nose = -1;
    for (Eigen::Index v = 0; v < mesh.vertices.rows(); ++v) {
        if (mesh.sub_labels[v] == body::kFace && (nose < 0 || mesh.vertices(v, 2) > mesh.vertices(nose, 2)))
            nose = v;
    }
    const Eigen::Vector3d pc = cam.rotation() * mesh.vertices.row(nose).transpose() + cam.translation();
    const int px = static_cast<int>(cam.fx * pc.x() / pc.z() + cam.cx),
              py = static_cast<int>(cam.fy * pc.y() / pc.z() + cam.cy);
    const int32_t p = py * cam.width + px;
    EXPECT_EQ(mdi.region[p], uint8_t(MeshRegion::kFace));
    EXPECT_FALSE(std::binary_search(main.begin(), main.end(), p));
    EXPECT_GT(mdi.main[p], mdi.body[p] + 0.05f);
    // Both hands show up: pixels left and right of the image centre.
    int left = 0, right = 0;
    for (int32_t q : hand) (q % cam.width < cam.width / 2 ? left : right)++;
    EXPECT_GT(left, 50);
    EXPECT_GT(right, 50);
}

// ---- LoadBoundMesh ----

struct Smpl2gsFixture {
    fs::path dir;
    std::string ply, mesh, pose;
    io::GaussianCloud cloud;
};

// smpl2gs through its library call: 2 poses (index 1 = arms down with betas and a translation), surface mode.
Smpl2gsFixture RunSmpl2gs(const std::string& name, bool rest) {
    Smpl2gsFixture fx;
    fx.dir = TempDir(name);
    fx.ply = (fx.dir / "human.ply").string();
    fx.mesh = (fx.dir / "body.ply").string();
    fx.pose = (fx.dir / "pose.npz").string();
    body::BodyPose p1 = ArmsDownPose();
    std::vector<float> poses(2 * 72, 0.f), betas(2 * 10, 0.f), trans(2 * 3, 0.f);
    for (int k = 0; k < 72; ++k) poses[72 + k] = static_cast<float>(p1.axis_angle[k]);
    betas[10 + 0] = 0.8f, betas[10 + 3] = -0.5f;
    trans[3 + 0] = 0.3f, trans[3 + 1] = 0.9f, trans[3 + 2] = -1.2f;
    io::Npz npz;
    npz.Set("poses", io::Array::From<float>({2, 72}, poses));
    npz.Set("betas", io::Array::From<float>({2, 10}, betas));
    npz.Set("trans", io::Array::From<float>({2, 3}, trans));
    io::WriteNpz(fx.pose, npz);
    body::Smpl2gsOptions o;
    o.pose_path = rest ? "" : fx.pose;
    o.index = 1;
    o.output = fx.ply;
    o.body_path = kModelPath;
    o.mesh_out = fx.mesh;
    o.gaussians.mode = body::GaussianMode::kSurface;
    o.gaussians.count = 3000;
    body::RunSmpl2gs(o);
    fx.cloud = io::ReadGaussianPly(fx.ply);
    return fx;
}

TEST(LoadBoundMesh, HeaderAndMeshRoutesGiveTheSameVertices) {
    for (bool rest : {false, true}) {
        const Smpl2gsFixture fx = RunSmpl2gs(rest ? "rest" : "posed", rest);
        const BoundMesh a = LoadBoundMesh(fx.cloud, fx.ply, "", "");
        const BoundMesh b = LoadBoundMesh(fx.cloud, fx.ply, "", fx.mesh);
        ASSERT_EQ(a.num_vertices(), DefaultModel().num_vertices());
        ASSERT_EQ(b.num_vertices(), a.num_vertices());
        EXPECT_EQ(a.faces, b.faces);
        EXPECT_LT((a.vertices - b.vertices).cwiseAbs().maxCoeff(), 1e-5) << rest;
        EXPECT_EQ(a.sub_labels, b.sub_labels);
        EXPECT_EQ(a.part_labels, b.part_labels);
        EXPECT_EQ(a.face_region, b.face_region);
        EXPECT_LT((a.center - b.center).norm(), 1e-12);
        // Centred: the mean vertex is the origin; the posed route really posed (the hands hang below the
        // chest).
        EXPECT_LT(a.vertices.colwise().mean().norm(), 1e-6);
        double hand_y = 0;
        int hands = 0;
        for (int v = 0; v < a.num_vertices(); ++v) {
            if (a.sub_labels[v] == body::kLeftHand) hand_y += a.vertices(v, 1), ++hands;
        }
        hand_y /= hands;
        if (rest) {
            EXPECT_GT(hand_y, 0.1);
        } else {
            EXPECT_LT(hand_y, -0.1);
            EXPECT_NEAR(a.center.y(), 0.9, 0.3);  // the translation is in the centre
        }
        // The body model can come from an override too.
        const BoundMesh c = LoadBoundMesh(fx.cloud, fx.ply, kModelPath, "");
        EXPECT_EQ(c.vertices, a.vertices);
        fs::remove_all(fx.dir);
    }
}

// InputError's message, with a check that it names `file`.
template <class F>
std::string ErrorOf(F&& f) {
    try {
        f();
    } catch (const InputError& e) {
        return e.what();
    }
    return "(no InputError)";
}

TEST(LoadBoundMesh, BadInputsNameTheFile) {
    const Smpl2gsFixture fx = RunSmpl2gs("bad", false);
    auto without = [&](const std::string& key) {
        io::GaussianCloud c = fx.cloud;
        c.comments.erase(std::remove_if(c.comments.begin(), c.comments.end(),
                                        [&](const std::string& s) { return s.rfind(key + " ", 0) == 0; }),
                         c.comments.end());
        return c;
    };
    // smpl2gs records the pose twice: its values (source_pose, read first) and its file (pose FILE index I,
    // what older PLYs have). An older PLY: neither → missing.
    auto older = [&] {
        io::GaussianCloud c = without("pose");
        c.comments.erase(std::remove_if(c.comments.begin(), c.comments.end(),
                                        [](const std::string& s) { return s.rfind("source_pose ", 0) == 0; }),
                         c.comments.end());
        return c;
    };
    EXPECT_EQ(ErrorOf([&] { LoadBoundMesh(older(), "human.ply", "", ""); }),
              "human.ply: comment 'pose' is missing; pass --mesh MESH.ply");
    {
        // The values alone are enough (a PLY made from a piped pose: `pose - index 0`) …
        io::GaussianCloud c = without("pose");
        c.comments.push_back("pose - index 0");
        EXPECT_EQ(LoadBoundMesh(c, fx.ply, "", "").vertices,
                  LoadBoundMesh(fx.cloud, fx.ply, "", "").vertices);
        // … a damaged record is an error naming it, and the wrong values fail the binding check as a wrong
        // file.
        for (std::string& x : c.comments)
            if (x.rfind("source_pose ", 0) == 0) x = x.substr(0, x.find(" trans"));
        EXPECT_NE(ErrorOf([&] { LoadBoundMesh(c, fx.ply, "", ""); }).find(fx.ply + ": comment 'source_pose'"),
                  std::string::npos);
        body::BodyPose wrong;
        wrong.axis_angle[3 * 16 + 2] = 1.2;
        for (std::string& x : c.comments)
            if (x.rfind("source_pose ", 0) == 0) x = body::SourcePoseComment(wrong);
        EXPECT_NE(ErrorOf([&] {
                      LoadBoundMesh(c, fx.ply, "", "");
                  }).find(fx.ply + ": property 'bind_face' the Gaussians lie a median"),
                  std::string::npos);
    }
    EXPECT_EQ(ErrorOf([&] { LoadBoundMesh(without("center"), "human.ply", "", ""); }),
              "human.ply: comment 'center' is missing; pass --mesh MESH.ply");
    EXPECT_NE(ErrorOf([&] {
                  LoadBoundMesh(without("body"), "human.ply", "", "");
              }).find("human.ply: comment 'body' is missing"),
              std::string::npos);
    {
        io::GaussianCloud c = older();
        c.comments.push_back("pose " + (fx.dir / "gone.npz").string() + " index 1");
        EXPECT_NE(ErrorOf([&] { LoadBoundMesh(c, fx.ply, "", ""); }).find(fx.ply + ": comment 'pose' names"),
                  std::string::npos);
        c.comments.back() = "pose " + fx.pose + " index 7";
        EXPECT_NE(ErrorOf([&] { LoadBoundMesh(c, fx.ply, "", ""); }).find("index 7 is out of range"),
                  std::string::npos);
        c.comments.back() = "pose - index 0";
        EXPECT_NE(ErrorOf([&] { LoadBoundMesh(c, fx.ply, "", ""); }).find("stdin"), std::string::npos);
        // The wrong pose of the file: the Gaussians are far from their bound points.
        c.comments.back() = "pose " + fx.pose + " index 0";
        EXPECT_NE(ErrorOf([&] {
                      LoadBoundMesh(c, fx.ply, "", "");
                  }).find(fx.ply + ": property 'bind_face' the Gaussians lie a median"),
                  std::string::npos);
    }
    // A mesh that is not the body model's: one face fewer, or faces in another order.
    {
        const BoundMesh good = LoadBoundMesh(fx.cloud, fx.ply, "", "");
        const std::string short_mesh = (fx.dir / "short.ply").string();
        body::WriteBodyMesh(short_mesh, good.vertices, good.faces.topRows(good.num_faces() - 1),
                            good.part_labels);
        EXPECT_EQ(ErrorOf([&] {
                      LoadBoundMesh(fx.cloud, fx.ply, "", short_mesh);
                  }).rfind(short_mesh + ": has 13718 vertices and 27419 faces", 0),
                  0u);
        body::RowMatrixX3i swapped = good.faces;
        swapped.row(5).swap(swapped.row(9));
        const std::string swapped_mesh = (fx.dir / "swapped.ply").string();
        body::WriteBodyMesh(swapped_mesh, good.vertices, swapped, good.part_labels);
        EXPECT_EQ(ErrorOf([&] {
                      LoadBoundMesh(fx.cloud, fx.ply, "", swapped_mesh);
                  }).rfind(swapped_mesh + ": face 5 differs", 0),
                  0u);
        EXPECT_EQ(ErrorOf([&] { LoadBoundMesh(fx.cloud, fx.ply, "", (fx.dir / "none.ply").string()); }),
                  (fx.dir / "none.ply").string() + ": no such mesh file");
    }
    // The binding itself.
    {
        io::GaussianCloud c = fx.cloud;
        c.binding.face[17] = 27420;
        EXPECT_NE(ErrorOf([&] {
                      LoadBoundMesh(c, "human.ply", "", fx.mesh);
                  }).find("human.ply: property 'bind_face' row 17 is 27420, but the mesh"),
                  std::string::npos);
        c.binding = {};
        EXPECT_NE(ErrorOf([&] {
                      LoadBoundMesh(c, "human.ply", "", fx.mesh);
                  }).find("human.ply: property 'bind_face' is missing"),
                  std::string::npos);
    }
    fs::remove_all(fx.dir);
}

}  // namespace
}  // namespace gh::refine
