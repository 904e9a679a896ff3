// partparse-features — the training input of the part-motion head (scripts/train_part_motion.py): for every
// labelled prompt of the given JSON files ([{"prompt": …, "moving": [part names]}, …]), MiniLM's last-layer
// token states, the moving-part labels and what the meaning parser alone (no head) reads. A developer tool,
// built beside partparse and not installed; docs/tools/partparse.md "The part-motion head".
#include <cstdio>
#include <exception>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "io/error.h"
#include "io/file.h"
#include "io/npz.h"
#include "parse/lexicon.h"
#include "parse/meaning_parser.h"
#include "parse/parts.h"
#include "text/minilm.h"

namespace {

int Run(int argc, char** argv) {
    std::string out;
    std::vector<std::string> inputs;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "-o" && i + 1 < argc) {
            out = argv[++i];
        } else if (a == "-h" || a == "--help") {
            std::printf("usage: partparse-features -o FEATURES.npz LABELLED.json…\n");
            return 0;
        } else if (!a.empty() && a[0] == '-') {
            std::fprintf(stderr, "partparse-features: unknown option %s\n", a.c_str());
            return 2;
        } else {
            inputs.push_back(a);
        }
    }
    if (out.empty() || inputs.empty()) {
        std::fprintf(stderr, "usage: partparse-features -o FEATURES.npz LABELLED.json…\n");
        return 2;
    }
    std::vector<std::string> prompts;
    std::vector<uint8_t> labels;
    for (const std::string& path : inputs) {
        const nlohmann::json j = nlohmann::json::parse(gh::io::ReadFileBytes(path));
        for (const auto& rec : j) {
            prompts.push_back(rec.at("prompt").get<std::string>());
            std::vector<uint8_t> row(gh::parse::kNumParts, 0);
            for (const auto& m : rec.at("moving")) {
                const int p = gh::parse::PartIndex(m.get<std::string>());
                if (p < 0) throw gh::InputError(path, "moving", "unknown part " + m.get<std::string>());
                row[p] = 1;
            }
            labels.insert(labels.end(), row.begin(), row.end());
        }
    }
    const auto lexicon = gh::parse::LoadLexicon(gh::parse::ResolveLexiconPath(""));
    gh::parse::MeaningOptions mo;
    mo.head_path = "none";
    const gh::parse::MeaningParser meaning(lexicon, mo);
    const std::vector<gh::parse::ParsedPrompt> parsed = meaning.ParseBatch(prompts);
    const auto encoder = gh::text::MiniLmEncoder::Load("");
    std::vector<uint8_t> parser_bits;
    std::vector<int64_t> offsets{0};
    std::vector<float> tokens;
    for (size_t i = 0; i < prompts.size(); ++i) {
        for (int p = 0; p < gh::parse::kNumParts; ++p)
            parser_bits.push_back(parsed[i].part_texts[p] != gh::parse::kDoNothing ? 1 : 0);
        const auto h = encoder.EncodeTokens(prompts[i]);
        tokens.insert(tokens.end(), h.data(), h.data() + h.size());
        offsets.push_back(offsets.back() + h.rows());
    }
    const auto n = static_cast<int64_t>(prompts.size());
    gh::io::Npz npz;
    npz.Set("prompts", gh::io::Array::FromStrings({n}, prompts));
    npz.Set("labels", gh::io::Array::From<uint8_t>({n, gh::parse::kNumParts}, labels));
    npz.Set("parser", gh::io::Array::From<uint8_t>({n, gh::parse::kNumParts}, parser_bits));
    npz.Set("offsets", gh::io::Array::From<int64_t>({n + 1}, offsets));
    npz.Set("tokens", gh::io::Array::From<float>({offsets.back(), gh::text::MiniLmEncoder::kDim}, tokens));
    gh::io::WriteNpz(out, npz, /*compress=*/false);
    std::fprintf(stderr, "partparse-features: %lld prompts, %lld tokens -> %s\n", static_cast<long long>(n),
                 static_cast<long long>(offsets.back()), out.c_str());
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    try {
        return Run(argc, argv);
    } catch (const std::exception& e) {
        std::fprintf(stderr, "partparse-features: %s\n", e.what());
        return 1;
    }
}
