// FID speed (library only, NPZ I/O excluded): the blocked covariance, the square root, and the whole FID of
// two sets (10,000 × 512 and the 50,000 × 2048, float64 throughout). bench/fid_vs_scipy.py compares
// the evalfid binary end to end against numpy + scipy.
#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

#include "eval/fid.h"

namespace {

using gh::eval::RowMatrixXd;

// Normals with column scales spread over two decades (the timing does not depend on the correlations).
RowMatrixXd Features(int64_t n, int64_t d, uint64_t seed, double shift) {
    std::mt19937_64 rng(seed);
    std::normal_distribution<double> g(0, 1);
    Eigen::RowVectorXd scale(d);
    for (int64_t k = 0; k < d; ++k)
        scale[k] = std::pow(10.0, -2.0 * static_cast<double>(k) / static_cast<double>(d));
    RowMatrixXd z(n, d);
    for (int64_t i = 0; i < n; ++i) {
        for (int64_t k = 0; k < d; ++k) z(i, k) = g(rng) * scale[k] + shift;
    }
    return z;
}

void BM_FidMoments(benchmark::State& state) {
    const RowMatrixXd x = Features(state.range(0), state.range(1), 1, 0);
    for (auto _ : state) benchmark::DoNotOptimize(gh::eval::ComputeMoments(x));
    state.counters["n"] = static_cast<double>(state.range(0));
    state.counters["dim"] = static_cast<double>(state.range(1));
}
BENCHMARK(BM_FidMoments)
    ->Args({10000, 512})
    ->Args({10000, 2048})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_FidDistance(benchmark::State& state) {
    const int64_t d = state.range(0);
    const auto a = gh::eval::ComputeMoments(Features(4 * d, d, 2, 0));
    const auto b = gh::eval::ComputeMoments(Features(4 * d, d, 3, 0.1));
    gh::eval::FidResult r;
    for (auto _ : state) benchmark::DoNotOptimize(r = gh::eval::FrechetDistance(a, b));
    state.counters["dim"] = static_cast<double>(d);
    state.counters["singular_values"] = r.singular_values ? 1 : 0;  // which path kAuto took
}
BENCHMARK(BM_FidDistance)->Arg(512)->Arg(2048)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Fid(benchmark::State& state) {
    const RowMatrixXd a = Features(state.range(0), state.range(1), 4, 0);
    const RowMatrixXd b = Features(state.range(0), state.range(1), 5, 0.05);
    gh::eval::FidResult r;
    for (auto _ : state) {
        benchmark::DoNotOptimize(
            r = gh::eval::FrechetDistance(gh::eval::ComputeMoments(a), gh::eval::ComputeMoments(b)));
    }
    state.counters["singular_values"] = r.singular_values ? 1 : 0;
    state.counters["n"] = static_cast<double>(state.range(0));
    state.counters["dim"] = static_cast<double>(state.range(1));
}
BENCHMARK(BM_Fid)->Args({10000, 512})->Args({50000, 2048})->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
