// all-MiniLM-L6-v2 encoding time per sentence on one core: a short prompt (7 tokens) and a long text
// truncated to the model's 256 tokens. Tokenisation is included (it is a few microseconds of the total).
// BM_MiniLmEncode* run the kernels the CPU picks by default (label: the ISA); BM_MiniLmIsa*/<isa> run each
// kernel build in the same process, for side-by-side comparisons (run with
// --benchmark_enable_random_interleaving=true on a loaded machine).
#include <benchmark/benchmark.h>
#include <tbb/global_control.h>

#include <string>
#include <vector>

#include "text/minilm.h"

namespace {

const gh::text::MiniLmEncoder& Encoder() {
    static const gh::text::MiniLmEncoder enc = gh::text::MiniLmEncoder::Load("");
    return enc;
}

std::string Text(int64_t which) {
    if (which == 0) return "a person raises both arms";
    std::string long_text;
    for (int i = 0; i < 40; ++i) long_text += "the person lifts the left arm and then kneels down slowly. ";
    return long_text;
}

// Arg 0: short prompt, 1: long text (256 tokens after truncation); bench/collect.py names both minilm_encode.
void BM_MiniLmEncode(benchmark::State& state) {
    // One core: EncodeBatch would use TBB, Encode is single-threaded, and Eigen is built without OpenMP.
    tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    const std::string text = Text(state.range(0));
    const auto& enc = Encoder();
    for (auto _ : state) benchmark::DoNotOptimize(enc.Encode(text).data());
    state.counters["tokens"] = static_cast<double>(enc.tokenizer().Encode(text).size());
    state.SetLabel(gh::text::MiniLmIsa());
}
BENCHMARK(BM_MiniLmEncode)->Arg(0)->Arg(1)->Unit(benchmark::kMillisecond);

// 32 short prompts through EncodeBatch on one thread (packed forward passes); time is per sentence.
void BM_MiniLmEncodeBatch(benchmark::State& state) {
    tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    const std::vector<std::string> texts(32, Text(0));
    const auto& enc = Encoder();
    for (auto _ : state) benchmark::DoNotOptimize(enc.EncodeBatch(texts).data());
    state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(texts.size()));  // sentences/s
    state.SetLabel(gh::text::MiniLmIsa());
}
BENCHMARK(BM_MiniLmEncodeBatch)->Unit(benchmark::kMillisecond);

// The same three cases on one named kernel build (Arg 0: short prompt, 1: long text, 2: batch of 32 short
// prompts); skipped where the CPU lacks the ISA. The process-wide choice is restored afterwards.
void BM_MiniLmIsa(benchmark::State& state, const char* isa) {
    tbb::global_control one_thread(tbb::global_control::max_allowed_parallelism, 1);
    const auto& enc = Encoder();
    const std::string before = gh::text::MiniLmIsa();
    try {
        gh::text::SetMiniLmIsa(isa);
    } catch (const std::exception& e) {
        state.SkipWithError(e.what());
        return;
    }
    if (state.range(0) == 2) {
        const std::vector<std::string> texts(32, Text(0));
        for (auto _ : state) benchmark::DoNotOptimize(enc.EncodeBatch(texts).data());
    } else {
        const std::string text = Text(state.range(0));
        for (auto _ : state) benchmark::DoNotOptimize(enc.Encode(text).data());
    }
    gh::text::SetMiniLmIsa(before);
}
BENCHMARK_CAPTURE(BM_MiniLmIsa, baseline, "baseline")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MiniLmIsa, avx2, "avx2")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_MiniLmIsa, avx512, "avx512")->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void BM_WordPieceTokenize(benchmark::State& state) {
    const std::string text = Text(state.range(0));
    const auto& tok = Encoder().tokenizer();
    for (auto _ : state) benchmark::DoNotOptimize(tok.Encode(text).data());
}
BENCHMARK(BM_WordPieceTokenize)->Arg(0)->Arg(1)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
