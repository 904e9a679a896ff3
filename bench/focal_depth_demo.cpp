// Focal depth loss demo (issue #10, seed 001 Eq. 4–8): the default body's surface Gaussians, the hand
// Gaussians displaced by noise, then positions alone optimised with Adam under L_fd over random views aimed
// at the hands. Prints the Embree mesh-depth time per 512² view, a finite-difference check of dL_fd/dμ
// through the splat backward, and the hand Gaussians' mean distance to the hand surface before and after (by
// initial distance too).
//
//   focal_depth_demo [--iters 300] [--views 4] [--size 256] [--lr 1e-3] [--lr-final LR/100] [--noise 0.015]
//                    [--count 20000] [--opacity 0.9] [--scale 1] [--hands-only 1] [--fixed 0] [--seed 0]
//                    [--threads N]
// --hands-only 1 zeroes the other Gaussians' position gradients (0: every position free); --fixed 1 renders
// the same views every iteration (a deterministic gradient); --noise 0 is the control: how far L_fd alone
// moves Gaussians that start on the surface. GH_DEMO_DUMP=FILE.png writes mesh depth | ED | 50·|ED − mesh| of
// the finite-difference view.
#include <tbb/global_control.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "body/body_gaussians.h"
#include "body/body_model.h"
#include "io/image.h"
#include "optim/adam.h"
#include "optim/schedule.h"
#include "refine/focal_depth.h"
#include "splat/rasterize.h"

namespace {

using namespace gh;
using Clock = std::chrono::steady_clock;

double Ms(Clock::time_point a, Clock::time_point b) {
    return std::chrono::duration<double, std::milli>(b - a).count();
}

struct Args {
    int iters = 300, views = 4, size = 256, count = 20000, threads = 0, hands_only = 1, fixed = 0;
    double lr = 1e-3, lr_final = -1, noise = 0.015, opacity = 0.9, scale = 1;
    uint64_t seed = 0;
};

Args Parse(int argc, char** argv) {
    Args a;
    for (int i = 1; i + 1 < argc; i += 2) {
        const std::string k = argv[i];
        const char* v = argv[i + 1];
        if (k == "--iters")
            a.iters = std::atoi(v);
        else if (k == "--views")
            a.views = std::atoi(v);
        else if (k == "--size")
            a.size = std::atoi(v);
        else if (k == "--count")
            a.count = std::atoi(v);
        else if (k == "--threads")
            a.threads = std::atoi(v);
        else if (k == "--hands-only")
            a.hands_only = std::atoi(v);
        else if (k == "--fixed")
            a.fixed = std::atoi(v);
        else if (k == "--lr")
            a.lr = std::atof(v);
        else if (k == "--lr-final")
            a.lr_final = std::atof(v);
        else if (k == "--noise")
            a.noise = std::atof(v);
        else if (k == "--opacity")
            a.opacity = std::atof(v);
        else if (k == "--scale")
            a.scale = std::atof(v);
        else if (k == "--seed")
            a.seed = std::strtoull(v, nullptr, 10);
        else {
            std::fprintf(stderr, "focal_depth_demo: unknown option %s\n", k.c_str());
            std::exit(2);
        }
    }
    if (a.lr_final < 0) a.lr_final = a.lr / 100;  // 3DGS: position lr decays 100-fold, log-linearly
    return a;
}

// Arms hanging (DESIGN §3's relaxed pose), as the tests use.
body::BodyPose ArmsDownPose() {
    body::BodyPose pose;
    pose.axis_angle[16 * 3 + 2] = -1.31;
    pose.axis_angle[17 * 3 + 2] = 1.31;
    pose.axis_angle[18 * 3 + 1] = -0.1;
    pose.axis_angle[19 * 3 + 1] = 0.1;
    return pose;
}

// Squared distance from p to triangle abc (Ericson, Real-Time Collision Detection §5.1.5).
double PointTriangleDistance2(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                              const Eigen::Vector3d& c) {
    const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
    const Eigen::Vector3d bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0 && d1 >= 0 && d3 <= 0) return (p - (a + d1 / (d1 - d3) * ab)).squaredNorm();
    const Eigen::Vector3d cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0 && d2 >= 0 && d6 <= 0) return (p - (a + d2 / (d2 - d6) * ac)).squaredNorm();
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
        return (p - (b + (d4 - d3) / ((d4 - d3) + (d5 - d6)) * (c - b))).squaredNorm();
    }
    const double denom = 1 / (va + vb + vc);
    return (p - (a + ab * (vb * denom) + ac * (vc * denom))).squaredNorm();
}

// Mean and median distance of the Gaussians `ids` to the triangles `tris` (brute force: a few thousand each).
std::vector<double> Distances(const std::vector<float>& means, const std::vector<int64_t>& ids,
                              const refine::BoundMesh& mesh, const std::vector<int>& tris) {
    std::vector<double> d(ids.size());
    for (size_t i = 0; i < ids.size(); ++i) {
        const Eigen::Vector3d p(means[3 * ids[i]], means[3 * ids[i] + 1], means[3 * ids[i] + 2]);
        double best = INFINITY;
        for (int f : tris) {
            best = std::min(best, PointTriangleDistance2(p, mesh.vertices.row(mesh.faces(f, 0)),
                                                         mesh.vertices.row(mesh.faces(f, 1)),
                                                         mesh.vertices.row(mesh.faces(f, 2))));
        }
        d[i] = std::sqrt(best);
    }
    return d;
}

std::pair<double, double> SurfaceDistance(const std::vector<float>& means, const std::vector<int64_t>& ids,
                                          const refine::BoundMesh& mesh, const std::vector<int>& tris) {
    std::vector<double> d = Distances(means, ids, mesh, tris);
    double sum = 0;
    for (double x : d) sum += x;
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return {sum / d.size(), d[d.size() / 2]};
}

}  // namespace

int main(int argc, char** argv) {
    const Args args = Parse(argc, argv);
    std::unique_ptr<tbb::global_control> threads;
    if (args.threads > 0) {
        threads =
            std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism, args.threads);
    }
    const body::BodyModel model = body::LoadBodyModel(body::ResolveBodyModelPath(""));
    const body::PosedBody posed = body::PoseBody(model, ArmsDownPose());
    const body::RowMatrixX3d vertices = posed.vertices.rowwise() - posed.vertices.colwise().mean();
    const refine::BoundMesh mesh = refine::MakeBoundMesh(model, vertices, "default body, arms down");
    const refine::MeshDepthRenderer renderer(mesh);

    // ---- Embree time per 512² view: whole body from an orbit, and close-ups of a hand ----
    Eigen::Vector3d hand_centre[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    {
        int n[2] = {0, 0};
        for (int v = 0; v < mesh.num_vertices(); ++v) {
            const int s = mesh.sub_labels[v];
            if (s == body::kLeftHand || s == body::kRightHand) {
                hand_centre[s - 1] += mesh.vertices.row(v).transpose();
                ++n[s - 1];
            }
        }
        for (int k = 0; k < 2; ++k) hand_centre[k] /= n[k];
    }
    {
        refine::MeshDepthImages img;
        for (int pass = 0; pass < 2; ++pass) {
            std::vector<double> ms;
            for (int i = 0; i < 48; ++i) {
                const splat::Camera cam =
                    pass == 0 ? splat::OrbitCamera(7.5 * i, 10, 2.5, Eigen::Vector3d::Zero(), 40, 512, 512)
                              : splat::OrbitCamera(7.5 * i, 10, 0.8, hand_centre[i % 2], 40, 512, 512);
                const auto t0 = Clock::now();
                renderer.Render(cam, &img);
                ms.push_back(Ms(t0, Clock::now()));
            }
            std::sort(ms.begin(), ms.end());
            std::printf(
                "Embree mesh depth (whole body + hands), 512x512, %s: median %.2f ms, min %.2f ms (%d "
                "threads)\n",
                pass == 0 ? "full-body orbit at 2.5 m" : "hand close-ups at 0.8 m", ms[ms.size() / 2], ms[0],
                tbb::this_task_arena::max_concurrency());
        }
    }

    // ---- The Gaussians ----
    body::BodyGaussianOptions go;
    go.mode = body::GaussianMode::kSurface;
    go.count = args.count;
    go.color = body::ColorScheme::kParts;
    go.opacity = args.opacity;
    go.seed = args.seed;
    io::GaussianCloud cloud = body::BodyToGaussians(model, vertices, go);
    for (float& s : cloud.log_scales)
        s += static_cast<float>(std::log(args.scale));  // --scale: smaller splats
    std::vector<int64_t> hand_ids, main_ids;
    std::vector<uint8_t> is_hand(cloud.size(), 0);
    for (int64_t i = 0; i < cloud.size(); ++i) {
        const uint8_t r = mesh.face_region[cloud.binding.face[i]];
        if (r == uint8_t(refine::MeshRegion::kHand))
            hand_ids.push_back(i), is_hand[i] = 1;
        else if (r == uint8_t(refine::MeshRegion::kMain) && i % 40 == 0)
            main_ids.push_back(i);  // a 1-in-40 sample
    }
    std::vector<int> hand_tris, all_tris;
    for (int f = 0; f < mesh.num_faces(); ++f) {
        all_tris.push_back(f);
        if (mesh.face_region[f] == uint8_t(refine::MeshRegion::kHand)) hand_tris.push_back(f);
    }
    std::mt19937_64 rng(args.seed + 1);
    std::normal_distribution<double> n01;
    for (int64_t i : hand_ids) {
        Eigen::Vector3d dir(n01(rng), n01(rng), n01(rng));
        dir.normalize();
        const double len = args.noise * n01(rng);  // along a random direction, σ = noise
        for (int k = 0; k < 3; ++k) cloud.means[3 * i + k] += static_cast<float>(len * dir[k]);
    }
    const auto before = SurfaceDistance(cloud.means, hand_ids, mesh, hand_tris);
    const std::vector<double> d0 = Distances(cloud.means, hand_ids, mesh, hand_tris);
    const auto main_before = SurfaceDistance(cloud.means, main_ids, mesh, all_tris);
    std::printf("%lld Gaussians (opacity %.2f), %zu on the hands displaced by σ = %.1f cm\n",
                static_cast<long long>(cloud.size()), args.opacity, hand_ids.size(), 100 * args.noise);

    // Views aimed at a hand: azimuth −180…180°, elevation −30…30°, distance 0.6–1.0 m, FOV 30–45°.
    auto sample_views = [&](int count) {
        std::vector<splat::Camera> cams;
        std::uniform_real_distribution<double> az(-180, 180), el(-30, 30), dist(0.6, 1.0), fov(30, 45);
        for (int v = 0; v < count; ++v) {
            const Eigen::Vector3d& c = hand_centre[rng() % 2];
            cams.push_back(
                splat::OrbitCamera(az(rng), el(rng), dist(rng), c, fov(rng), args.size, args.size));
        }
        return cams;
    };
    const refine::FocalDepthOptions fopt;
    splat::RenderOptions ropt;  // depth outputs on

    // ---- Finite differences of L_fd with respect to hand Gaussian means, through the splat backward ----
    {
        const std::vector<splat::Camera> cams = sample_views(1);
        const splat::Camera& cam = cams[0];
        splat::RenderState state;
        splat::RenderOutput out;
        refine::FocalDepthWorkspace ws;
        splat::RenderGradients gout;
        splat::GaussianGradients grads;
        splat::Render(splat::ViewOf(cloud), cam, ropt, &state, &out);
        refine::FocalDepth(renderer, cam, out.depth_expected, fopt, 1.0, &gout.depth_expected, &ws);
        splat::RenderBackward(splat::ViewOf(cloud), cam, ropt, state, gout, &grads);
        if (std::getenv("GH_DEMO_DUMP")) {
            // Debug images: mesh depth | ED | |difference|·50 on the hand mask, normalised over the hand
            // mask.
            const int W = cam.width;
            float lo = INFINITY, hi = 0;
            for (int32_t p : ws.hand_pixels)
                lo = std::min(lo, ws.mesh.body[p]), hi = std::max(hi, ws.mesh.body[p]);
            std::vector<float> img(static_cast<size_t>(3 * W) * W, 0.f);
            for (int y = 0; y < W; ++y) {
                for (int x = 0; x < W; ++x) {
                    const int p = y * W + x;
                    auto norm = [&](float d) {
                        return d > 0 ? std::clamp(1 - (d - lo) / (hi - lo + 1e-6f), 0.f, 1.f) : 0.f;
                    };
                    img[y * 3 * W + x] =
                        ws.mesh.hands[p] > 0 ? norm(ws.mesh.body[p]) : 0.3f * norm(ws.mesh.body[p]);
                    img[y * 3 * W + W + x] = ws.mesh.hands[p] > 0 ? norm(out.depth_expected[p])
                                                                  : 0.3f * norm(out.depth_expected[p]);
                    img[y * 3 * W + 2 * W + x] =
                        ws.mesh.hands[p] > 0
                            ? std::min(1.f, 50 * std::abs(out.depth_expected[p] - ws.mesh.body[p]))
                            : 0.f;
                }
            }
            io::WritePng8(std::getenv("GH_DEMO_DUMP"), 3 * W, W, 1, img.data(), io::Transfer::kLinear);
        }
        int64_t empty = 0, thin = 0;
        for (int32_t p : ws.hand_pixels) empty += out.depth_expected[p] == 0, thin += out.alpha[p] < 0.5f;
        std::printf("hand mask %zu pixels: ED = 0 at %lld, alpha < 0.5 at %lld; main mask %zu pixels\n",
                    ws.hand_pixels.size(), static_cast<long long>(empty), static_cast<long long>(thin),
                    ws.main_pixels.size());
        auto loss_at = [&]() {
            splat::RenderOutput o;
            splat::Render(splat::ViewOf(cloud), cam, ropt, nullptr, &o);
            refine::FocalDepthWorkspace w;
            return refine::FocalDepth(renderer, cam, o.depth_expected, fopt, 1.0, nullptr, &w).total;
        };
        // The five hand coordinates with the largest analytic gradient.
        std::vector<std::pair<double, int64_t>> order;
        for (int64_t i : hand_ids) {
            for (int k = 0; k < 3; ++k) order.push_back({-std::abs(grads.means[3 * i + k]), 3 * i + k});
        }
        std::sort(order.begin(), order.end());
        std::printf("dL_fd/dmu, analytic vs central difference (h = 1e-4 m), one hand view:\n");
        for (int j = 0; j < 5 && j < static_cast<int>(order.size()); ++j) {
            const int64_t q = order[j].second;
            const float keep = cloud.means[q];
            cloud.means[q] = keep + 1e-4f;
            const double lp = loss_at();
            cloud.means[q] = keep - 1e-4f;
            const double lm = loss_at();
            cloud.means[q] = keep;
            const double fd =
                (lp - lm) / (static_cast<double>(keep + 1e-4f) - static_cast<double>(keep - 1e-4f));
            std::printf("  Gaussian %lld axis %lld: analytic %+.5e  fd %+.5e  rel. diff %.2e\n",
                        static_cast<long long>(q / 3), static_cast<long long>(q % 3), grads.means[q], fd,
                        std::abs(fd - grads.means[q]) / std::max(std::abs(fd), 1e-30));
        }
    }

    // ---- Positions alone under L_fd ----
    optim::Adam adam;
    adam.AddGroup("means", cloud.size(), 3, args.lr);
    splat::ViewBatch batch;
    std::vector<splat::RenderGradients> gouts(args.views);
    std::vector<refine::FocalDepthWorkspace> ws(args.views);
    splat::GaussianGradients grads;
    grads.Resize(cloud.size(), cloud.sh_degree);
    double seconds_mesh = 0;
    const std::vector<splat::Camera> fixed_cams = sample_views(args.views);
    const auto t_start = Clock::now();
    for (int it = 0; it <= args.iters; ++it) {
        if (it % 50 == 0 || it == args.iters) {
            const auto d = SurfaceDistance(cloud.means, hand_ids, mesh, hand_tris);
            std::printf("iter %4d: hand Gaussians to the hand surface mean %.2f mm, median %.2f mm\n", it,
                        1e3 * d.first, 1e3 * d.second);
            if (it == args.iters) break;
        }
        // --fixed 1: the same views every iteration (a deterministic full-batch gradient).
        const std::vector<splat::Camera> cams = args.fixed ? fixed_cams : sample_views(args.views);
        const splat::GaussianView gv = splat::ViewOf(cloud);
        splat::RenderViews(gv, cams, ropt, &batch);
        double loss = 0, loss_hand = 0, loss_main = 0;
        for (int v = 0; v < args.views; ++v) {
            std::vector<float>& g = gouts[v].depth_expected;
            g.assign(static_cast<size_t>(args.size) * args.size, 0.f);
            const auto t0 = Clock::now();
            const refine::FocalDepthTerms t = refine::FocalDepth(
                renderer, cams[v], batch.outputs[v].depth_expected, fopt, 1.0 / args.views, &g, &ws[v]);
            loss += t.total, loss_hand += t.hand.loss, loss_main += t.main.loss;
            seconds_mesh += Ms(t0, Clock::now()) / 1e3;
        }
        std::fill(grads.means.begin(), grads.means.end(), 0.f);
        splat::RenderViewsBackward(gv, cams, ropt, gouts, &batch, &grads);
        if (args.hands_only) {
            for (int64_t i = 0; i < cloud.size(); ++i) {
                if (!is_hand[i]) grads.means[3 * i] = grads.means[3 * i + 1] = grads.means[3 * i + 2] = 0.f;
            }
        }
        adam.SetLearningRate(0, optim::ExponentialDecay(args.lr, args.lr_final, it, args.iters));
        adam.Step({cloud.means.data()}, {grads.means.data()});
        if (it % 50 == 0) {
            std::printf("          L_fd (mean over views) %.4f = L_hand %.4f + L_main %.4f\n",
                        loss / args.views, loss_hand / args.views, loss_main / args.views);
        }
    }
    const double total_s = std::chrono::duration<double>(Clock::now() - t_start).count();
    {
        // By initial distance: which Gaussians the loss moves back, which it lets wander.
        const std::vector<double> d1 = Distances(cloud.means, hand_ids, mesh, hand_tris);
        const double edges[] = {0, 0.002, 0.005, 0.01, 0.02, 1};
        for (int b = 0; b < 5; ++b) {
            double s0 = 0, s1 = 0;
            int n = 0;
            for (size_t i = 0; i < d0.size(); ++i) {
                if (d0[i] >= edges[b] && d0[i] < edges[b + 1]) s0 += d0[i], s1 += d1[i], ++n;
            }
            if (n)
                std::printf("  initial distance %4.0f-%4.0f mm: %4d Gaussians, mean %.2f -> %.2f mm\n",
                            1e3 * edges[b], 1e3 * std::min(edges[b + 1], 0.1), n, 1e3 * s0 / n, 1e3 * s1 / n);
        }
    }
    const auto after = SurfaceDistance(cloud.means, hand_ids, mesh, hand_tris);
    const auto main_after = SurfaceDistance(cloud.means, main_ids, mesh, all_tris);
    std::printf(
        "settings: %d iterations x %d views at %dx%d, Adam lr %.1e -> %.1e (beta 0.9, 0.99), positions only, "
        "L_fd with lambda0 = %.1f\n",
        args.iters, args.views, args.size, args.size, args.lr, args.lr_final, fopt.lambda_main);
    std::printf(
        "hand Gaussians (%zu) to the hand surface: mean %.2f mm -> %.2f mm, median %.2f mm -> %.2f mm\n",
        hand_ids.size(), 1e3 * before.first, 1e3 * after.first, 1e3 * before.second, 1e3 * after.second);
    std::printf("main-body sample (%zu, not displaced) to the body surface: mean %.2f mm -> %.2f mm\n",
                main_ids.size(), 1e3 * main_before.first, 1e3 * main_after.first);
    std::printf("time: %.1f s in all, %.1f ms per view for mesh depth + loss\n", total_s,
                1e3 * seconds_mesh / (args.iters * args.views));
    return 0;
}
