// Splat rasteriser speed on a posed body: forward and forward+backward, 6,890 and 100,000 surface Gaussians,
// 512² and 1024², front and side views. Counters: Gaussian-pixel evaluations (each Gaussian's box ∩ tile, the
// work the kernel schedules) per second and the fraction of the DESIGN.md §4 cost model (2.7 G/s forward,
// 0.9 G/s forward+backward on 2 AVX2 cores).
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <tbb/global_control.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>
#include <tuple>

#include "body/body_gaussians.h"
#include "body/body_model.h"
#include "io/gaussian_ply.h"
#include "splat/rasterize.h"
#include "splat/rasterize_internal.h"

namespace {

using gh::splat::Camera;

const gh::body::BodyModel& Model() {
    static const gh::body::BodyModel m = gh::body::LoadBodyModel(gh::body::ResolveBodyModelPath(""));
    return m;
}

// Surface Gaussians on the rest-pose body, random colours, opacity 0.5 (cached per count).
const gh::io::GaussianCloud& Body(int64_t count) {
    static std::map<int64_t, gh::io::GaussianCloud> cache;
    auto it = cache.find(count);
    if (it != cache.end()) return it->second;
    gh::body::BodyPose pose;
    const gh::body::PosedBody posed = gh::body::PoseBody(Model(), pose);
    gh::body::BodyGaussianOptions o;
    o.mode = gh::body::GaussianMode::kSurface;
    o.count = count;
    o.color = gh::body::ColorScheme::kRandom;
    o.opacity = 0.5;
    return cache.emplace(count, gh::body::BodyToGaussians(Model(), posed.vertices, o)).first->second;
}

// OpenCV camera on +Z (front) or +X (side) of the body centre, 45° vertical fov, 2.6 m away.
Camera BodyCamera(const gh::io::GaussianCloud& cloud, int size, bool side) {
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (int64_t i = 0; i < cloud.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], double(cloud.means[i * 3 + k]));
            hi[k] = std::max(hi[k], double(cloud.means[i * 3 + k]));
        }
    }
    const Eigen::Vector3d center = 0.5 * (lo + hi);
    Eigen::Matrix3d r;  // rows: camera x (right), y (down), z (forward) in world
    Eigen::Vector3d eye;
    if (side) {
        r << 0, 0, -1, 0, -1, 0, -1, 0, 0;
        eye = center + Eigen::Vector3d(2.6, 0, 0);
    } else {
        r << 1, 0, 0, 0, -1, 0, 0, 0, -1;
        eye = center + Eigen::Vector3d(0, 0, 2.6);
    }
    Camera cam;
    cam.width = cam.height = size;
    cam.fx = cam.fy = size / (2 * std::tan(22.5 * M_PI / 180));
    cam.cx = cam.cy = size / 2.0;
    cam.world_to_camera.setIdentity();
    cam.world_to_camera.topLeftCorner<3, 3>() = r;
    cam.world_to_camera.topRightCorner<3, 1>() = -r * eye;
    return cam;
}

// Pixels the kernel evaluates: Σ over (tile, Gaussian) pairs of |box ∩ tile|.
// Process CPU time (all threads) in seconds: under load from other jobs this is steadier than wall time.
double ProcessCpuSeconds() {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
           1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double Evaluations(const gh::splat::RenderState& state) {
    const auto& st = state.impl().state;
    const int ts = gh::splat::internal::kTileSize;
    double total = 0;
    for (int t = 0; t < st.tiles_x * st.tiles_y; ++t) {
        const int x0 = (t % st.tiles_x) * ts, y0 = (t / st.tiles_x) * ts;
        for (int64_t e = st.tile_offsets[t]; e < st.tile_offsets[t + 1]; ++e) {
            const auto& b = st.splats[st.tile_entries[e]].box;
            const int w = std::min(b[2], x0 + ts - 1) - std::max(b[0], x0) + 1;
            const int h = std::min(b[3], y0 + ts - 1) - std::max(b[1], y0) + 1;
            total += double(w) * h;
        }
    }
    return total;
}

// Args: Gaussians, image size, view (0 front, 1 side).
void BM_SplatForward(benchmark::State& state) {
    const auto& cloud = Body(state.range(0));
    const Camera cam = BodyCamera(cloud, static_cast<int>(state.range(1)), state.range(2) != 0);
    const gh::splat::GaussianView view = gh::splat::ViewOf(cloud);
    gh::splat::RenderOptions opt;
    gh::splat::RenderState rs;
    gh::splat::RenderOutput out;                   // reused: no per-frame allocation
    gh::splat::Render(view, cam, opt, &rs, &out);  // once with a state, for the work counters below
    const double cpu0 = ProcessCpuSeconds();
    for (auto _ : state) {
        // As a viewer or gsrender renders: no RenderState (nothing kept for a backward pass).
        gh::splat::Render(view, cam, opt, nullptr, &out);
        benchmark::DoNotOptimize(out.rgb.data());
    }
    state.counters["cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu0) / double(state.iterations());
    const double evals = Evaluations(rs);
    state.counters["gaussians"] = static_cast<double>(cloud.size());
    state.counters["width"] = cam.width;
    state.counters["height"] = cam.height;
    state.counters["evals"] = evals;
    state.counters["pairs"] = static_cast<double>(rs.impl().state.tile_entries.size());
    state.counters["evals_per_s"] = benchmark::Counter(evals, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["cost_model_fraction"] =
        benchmark::Counter(evals / 2.7e9, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["fps"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_SplatForwardBackward(benchmark::State& state) {
    const auto& cloud = Body(state.range(0));
    const Camera cam = BodyCamera(cloud, static_cast<int>(state.range(1)), state.range(2) != 0);
    const gh::splat::GaussianView view = gh::splat::ViewOf(cloud);
    gh::splat::RenderOptions opt;
    gh::splat::RenderState rs;
    gh::splat::RenderGradients g;
    const size_t pixels = static_cast<size_t>(cam.width) * cam.height;
    std::mt19937 rng(0);
    std::normal_distribution<float> n(0.f, 1.f);
    g.rgb.resize(pixels * 3);
    for (auto& x : g.rgb) x = n(rng);
    g.alpha.assign(pixels, 0.1f);
    gh::splat::GaussianGradients grads;
    grads.Resize(cloud.size(), cloud.sh_degree);
    const double cpu0 = ProcessCpuSeconds();
    gh::splat::RenderOutput out;
    for (auto _ : state) {
        gh::splat::Render(view, cam, opt, &rs, &out);
        gh::splat::RenderBackward(view, cam, opt, rs, g, &grads);
        benchmark::DoNotOptimize(grads.means.data());
    }
    state.counters["cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu0) / double(state.iterations());
    const double evals = Evaluations(rs);
    state.counters["gaussians"] = static_cast<double>(cloud.size());
    state.counters["width"] = cam.width;
    state.counters["height"] = cam.height;
    state.counters["evals"] = evals;
    state.counters["pairs"] = static_cast<double>(rs.impl().state.tile_entries.size());
    state.counters["evals_per_s"] = benchmark::Counter(evals, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["cost_model_fraction"] =
        benchmark::Counter(evals / 0.9e9, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["fps"] = benchmark::Counter(1, benchmark::Counter::kIsIterationInvariantRate);
}

// One SDS iteration's renderer work (seed 000: 8 fixed cameras evenly on a circle of radius 3 around the
// body): 8 views at 512², forward + backward, through RenderViews / RenderViewsBackward. Arg: Gaussians.
void BM_SplatViews8ForwardBackward(benchmark::State& state) {
    const auto& cloud = Body(state.range(0));
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (int64_t i = 0; i < cloud.size(); ++i) {
        for (int k = 0; k < 3; ++k) {
            lo[k] = std::min(lo[k], double(cloud.means[i * 3 + k]));
            hi[k] = std::max(hi[k], double(cloud.means[i * 3 + k]));
        }
    }
    const std::vector<Camera> cams = gh::splat::OrbitCameras(8, 0.0, 3.0, 0.5 * (lo + hi), 40.0, 512, 512);
    const gh::splat::GaussianView view = gh::splat::ViewOf(cloud);
    gh::splat::RenderOptions opt;
    std::vector<gh::splat::RenderGradients> g(cams.size());
    std::mt19937 rng(0);
    std::normal_distribution<float> n(0.f, 1.f);
    for (auto& gv : g) {
        gv.rgb.resize(512 * 512 * 3);
        for (auto& x : gv.rgb) x = n(rng);
    }
    gh::splat::ViewBatch batch;
    gh::splat::GaussianGradients grads;
    const double cpu0 = ProcessCpuSeconds();
    for (auto _ : state) {
        gh::splat::RenderViews(view, cams, opt, &batch);
        gh::splat::RenderViewsBackward(view, cams, opt, g, &batch, &grads);
        benchmark::DoNotOptimize(grads.means.data());
    }
    state.counters["cpu_ms"] = 1e3 * (ProcessCpuSeconds() - cpu0) / double(state.iterations());
    state.counters["gaussians"] = static_cast<double>(cloud.size());
    state.counters["width"] = 512;
    state.counters["height"] = 512;
    state.counters["views"] = 8;
}
BENCHMARK(BM_SplatViews8ForwardBackward)->Arg(6890)->Unit(benchmark::kMillisecond)->UseRealTime();

// Backward pass alone on one thread (the per-core comparison with a serial peer kernel): the forward runs
// once outside the timing. Args: Gaussians, size.
void BM_SplatBackwardOneThread(benchmark::State& state) {
    tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
    const auto& cloud = Body(state.range(0));
    const Camera cam = BodyCamera(cloud, static_cast<int>(state.range(1)), false);
    const gh::splat::GaussianView view = gh::splat::ViewOf(cloud);
    gh::splat::RenderOptions opt;
    gh::splat::RenderState rs;
    gh::splat::RenderOutput out;
    gh::splat::Render(view, cam, opt, &rs, &out);
    gh::splat::RenderGradients g;
    std::mt19937 rng(0);
    std::normal_distribution<float> n(0.f, 1.f);
    g.rgb.resize(out.rgb.size());
    for (auto& x : g.rgb) x = n(rng);
    g.alpha.assign(out.alpha.size(), 0.1f);
    gh::splat::GaussianGradients grads;
    grads.Resize(cloud.size(), cloud.sh_degree);
    for (auto _ : state) {
        gh::splat::RenderBackward(view, cam, opt, rs, g, &grads);
        benchmark::DoNotOptimize(grads.means.data());
    }
    state.counters["gaussians"] = static_cast<double>(cloud.size());
    state.counters["width"] = cam.width;
    state.counters["height"] = cam.height;
    state.counters["threads"] = 1;
}
BENCHMARK(BM_SplatBackwardOneThread)->Args({100000, 512})->Unit(benchmark::kMillisecond)->UseRealTime();

void Cases(benchmark::internal::Benchmark* b) {
    for (int64_t count : {6890, 100000}) {
        for (int64_t size : {512, 1024}) {
            for (int64_t side : {0, 1}) b->Args({count, size, side});
        }
    }
}

BENCHMARK(BM_SplatForward)->Apply(Cases)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_SplatForwardBackward)->Apply(Cases)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
