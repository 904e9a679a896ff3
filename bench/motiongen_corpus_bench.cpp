// The synthetic corpus's speed (issue #8: ≥ 100,000 training samples in under a minute on 2 cores): samples/s
// of the generator alone and with partparse's rule part texts, on 1 and 2 threads. The whole CLI run
// (inventory, generation, parsing, NPZ writing) is timed in docs/data.md.
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include "motion/corpus.h"
#include "motion/synthetic.h"

namespace {

const gh::motion::ActionInventory& Inventory() {
    static const gh::motion::ActionInventory inv =
        gh::motion::LoadActionInventory(std::string(GH_DATA_DIR) + "/motion/actions.json");
    return inv;
}

void BM_CorpusGenerate(benchmark::State& state) {
    tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                                static_cast<size_t>(state.range(0)));
    const int64_t n = 20000;
    for (auto _ : state)
        benchmark::DoNotOptimize(gh::motion::GenerateSplit(Inventory(), 0, gh::motion::kTrain, n));
    state.SetItemsProcessed(state.iterations() * n);
}

void BM_CorpusGenerateAndParse(benchmark::State& state) {
    tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                                static_cast<size_t>(state.range(0)));
    const int64_t n = 20000;
    for (auto _ : state) {
        gh::motion::Corpus c = gh::motion::MakeSyntheticCorpus(Inventory(), 0, "train", n);
        gh::motion::ParseCorpusTexts(&c, "");
        benchmark::DoNotOptimize(c.parsed_part_texts.data());
    }
    state.SetItemsProcessed(state.iterations() * n);
}

}  // namespace

BENCHMARK(BM_CorpusGenerate)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_CorpusGenerateAndParse)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_MAIN();
