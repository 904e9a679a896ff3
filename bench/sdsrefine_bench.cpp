// sdsrefine's renderer-side cost per iteration (issue #10: ≤ 0.1 s for 6,890 Gaussians, 8 views at 512², on 2
// cores): the real loop (RunSdsrefine) on the rest-pose body, its own timers split into render + backward +
// Adam (the reported time), the guidance and the focal depth loss. The palette guidance stands in for the
// prior (its cost is reported apart, as the issue asks).
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <map>

#include "body/body_gaussians.h"
#include "body/body_model.h"
#include "cli/log.h"
#include "io/gaussian_ply.h"
#include "refine/refine.h"

namespace {

namespace fs = std::filesystem;

// The rest-pose body as smpl2gs would write it (surface samples, random colours, part labels), once per
// count.
std::string BodyPly(int64_t count) {
    static std::map<int64_t, std::string> cache;
    if (auto it = cache.find(count); it != cache.end()) return it->second;
    static const gh::body::BodyModel model = gh::body::LoadBodyModel(gh::body::ResolveBodyModelPath(""));
    const gh::body::PosedBody posed = gh::body::PoseBody(model, gh::body::BodyPose{});
    gh::body::BodyGaussianOptions o;
    o.mode = gh::body::GaussianMode::kSurface;
    o.count = count;
    o.color = gh::body::ColorScheme::kRandom;
    const fs::path dir = fs::temp_directory_path() / ("gh_sdsrefine_bench_" + std::to_string(::getpid()));
    fs::create_directories(dir);
    const std::string path = (dir / ("body_" + std::to_string(count) + ".ply")).string();
    gh::io::GaussianCloud cloud = gh::body::BodyToGaussians(model, posed.vertices, o);
    // The header smpl2gs writes, so the focal depth loss can rebuild the bound mesh.
    cloud.comments = {"body " + model.source, "pose rest", "center 0 0 0"};
    gh::io::WriteGaussianPly(path, cloud);
    return cache.emplace(count, path).first->second;
}

void BM_SdsrefineIteration(benchmark::State& state) {
    gh::cli::SetLogContext("sdsrefine_bench", gh::cli::Verbosity::kQuiet);
    gh::refine::SdsrefineOptions o;
    o.input = BodyPly(state.range(0));
    o.output = o.input + ".out.ply";
    o.guide = gh::refine::GuideKind::kPalette;
    o.prompt = "a man in a red shirt and blue jeans";
    o.views = 8;
    o.size = 512;
    o.iterations = 10;
    o.free_positions = state.range(1) != 0;
    o.focal_depth = 0;  // measured by its own row
    o.densify = 0;
    o.log_every = 0;
    double render = 0, guidance = 0, iterations = 0;
    for (auto _ : state) {
        const gh::refine::SdsrefineResult r = gh::refine::RunSdsrefine(o);
        render += r.render_seconds;
        guidance += r.guidance_seconds;
        iterations += static_cast<double>(r.iterations);
        state.SetIterationTime(r.render_seconds / static_cast<double>(r.iterations));
    }
    state.counters["guidance_ms"] = 1e3 * guidance / iterations;
    state.counters["gaussians"] = static_cast<double>(state.range(0));
    state.counters["views"] = 8;
    state.counters["free_positions"] = static_cast<double>(state.range(1));
}
// Manual time = render + backward + Adam per iteration.
BENCHMARK(BM_SdsrefineIteration)
    ->Args({6890, 0})
    ->Args({6890, 1})
    ->Args({100000, 0})
    ->Args({100000, 1})
    ->Iterations(3)
    ->UseManualTime()
    ->Unit(benchmark::kMillisecond);

// The focal depth loss per iteration (Embree mesh depth of 8 views + Pearson terms), free positions.
void BM_SdsrefineFocalDepth(benchmark::State& state) {
    gh::cli::SetLogContext("sdsrefine_bench", gh::cli::Verbosity::kQuiet);
    gh::refine::SdsrefineOptions o;
    o.input = BodyPly(6890);
    o.output = o.input + ".depth.ply";
    o.guide = gh::refine::GuideKind::kPalette;
    o.prompt = "a person";
    o.views = 8;
    o.size = 512;
    o.iterations = 10;
    o.free_positions = true;
    o.focal_depth = 1;
    o.densify = 0;
    o.log_every = 0;
    double depth = 0, iterations = 0;
    for (auto _ : state) {
        const gh::refine::SdsrefineResult r = gh::refine::RunSdsrefine(o);
        depth += r.depth_seconds;
        iterations += static_cast<double>(r.iterations);
        state.SetIterationTime(r.depth_seconds / static_cast<double>(r.iterations));
    }
    state.counters["views"] = 8;
}
BENCHMARK(BM_SdsrefineFocalDepth)->Iterations(3)->UseManualTime()->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
