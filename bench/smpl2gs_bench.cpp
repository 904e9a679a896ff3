// smpl2gs speed: posing the body (LBS) and building the Gaussians (surface sampling + CGAL k-NN scales).
#include <benchmark/benchmark.h>

#include "body/body_gaussians.h"
#include "body/body_model.h"
#include "io/gaussian_ply.h"

namespace {

const gh::body::BodyModel& Model() {
    static const gh::body::BodyModel m = gh::body::LoadBodyModel(gh::body::ResolveBodyModelPath(""));
    return m;
}

gh::body::BodyPose SomePose() {
    gh::body::BodyPose p;
    for (int k = 0; k < gh::body::kSmplPoseDim; ++k) p.axis_angle[k] = 0.2 * std::sin(1.7 * k);
    p.betas.assign(10, 0.5);
    return p;
}

void BM_PoseBody(benchmark::State& state) {
    auto pose = SomePose();
    for (auto _ : state) benchmark::DoNotOptimize(gh::body::PoseBody(Model(), pose));
    state.counters["vertices"] = Model().num_vertices();
}
BENCHMARK(BM_PoseBody)->Unit(benchmark::kMillisecond);

void BM_Smpl2gs(benchmark::State& state) {
    gh::body::PosedBody posed = gh::body::PoseBody(Model(), SomePose());
    gh::body::BodyGaussianOptions o;
    o.mode = state.range(0) == 0 ? gh::body::GaussianMode::kVertex : gh::body::GaussianMode::kSurface;
    o.count = state.range(0);
    int64_t n = 0;
    for (auto _ : state) {
        gh::io::GaussianCloud c = gh::body::BodyToGaussians(Model(), posed.vertices, o);
        n = c.size();
        benchmark::DoNotOptimize(c.means.data());
    }
    state.counters["gaussians"] = static_cast<double>(n);
}
// 0 = vertex mode (one per vertex); otherwise the surface sample count.
BENCHMARK(BM_Smpl2gs)->Arg(0)->Arg(100000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_WriteGaussianPly(benchmark::State& state) {
    gh::body::PosedBody posed = gh::body::PoseBody(Model(), SomePose());
    gh::body::BodyGaussianOptions o;
    o.mode = gh::body::GaussianMode::kSurface;
    o.count = 100000;
    gh::io::GaussianCloud c = gh::body::BodyToGaussians(Model(), posed.vertices, o);
    for (auto _ : state) benchmark::DoNotOptimize(gh::io::GaussianCloudToPly(c));
    state.counters["gaussians"] = static_cast<double>(c.size());
}
BENCHMARK(BM_WriteGaussianPly)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
