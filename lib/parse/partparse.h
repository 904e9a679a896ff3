// partparse: text → six body-part descriptions (seed 000 stage 1). The testable entry point behind
// tools/partparse; the output layout is documented in docs/tools/partparse.md.
#pragma once

#include <string>
#include <vector>

#include "parse/llm_parser.h"
#include "parse/parts.h"

namespace gh::parse {

struct PartparseOptions {
    std::vector<std::string> words;    // positional TEXT…, joined by spaces into one prompt; {"-"} = stdin
    std::string text_file;             // one prompt per line (blank lines and "#" comments skipped)
    std::string output = "parts.npz";  // .json → JSON; "-" → NPZ (or JSON with `json`) on stdout
    bool json = false;                 // force JSON whatever the extension
    bool batch = false;                // (N,) layout even for one prompt
    std::string lexicon_path;          // empty = ResolveLexiconPath's search
    std::string parser = "meaning";    // offline backend: "meaning" (inventory + MiniLM) or "rules"
    std::string actions_path;          // the action inventory; empty = its search (data/motion/actions.json)
    double threshold = -1;             // meaning match threshold; < 0 = kDefaultMeaningThreshold
    std::string motion_head;           // the part-motion head's weights; empty = its search, "none" = off
    bool llm_check = true;             // LLM part texts must match the inventory (meaning threshold)
    bool use_llm = false;              // set when --llm is given
    LlmOptions llm;
    bool llm_fallback = false;  // on LLM failure warn and use the rules instead of failing
    bool embed = false;         // add MiniLM part_emb / text_emb
    std::string minilm_dir;     // empty = gh::text::ResolveMiniLmDir's search

    // Throws UsageError: no input or two inputs, --model without --llm, bad --timeout / --retries, ….
    void Check() const;
};

// Reads the prompts the options name. Throws InputError for an unreadable file or empty prompts.
std::vector<std::string> ReadPrompts(const PartparseOptions& options);

// Parses every prompt with the chosen backend (LLM with optional rule fallback, else rules).
std::vector<ParsedPrompt> ParsePrompts(const PartparseOptions& options,
                                       const std::vector<std::string>& prompts);

// all-MiniLM-L6-v2 embeddings of the part texts and the generalised text (384-d, unit length).
struct Embeddings {
    std::vector<float> part_emb;  // N·6·384, record-major in part order
    std::vector<float> text_emb;  // N·384
};
Embeddings EmbedRecords(const std::vector<ParsedPrompt>& records, const std::string& minilm_dir);

// Serialisations (single record keeps DESIGN §2's () / (6,) shapes unless `batch`); `emb` may be null.
std::string ToJson(const std::vector<ParsedPrompt>& records, bool batch, const Embeddings* emb = nullptr);
void WriteParts(const std::string& path, const std::vector<ParsedPrompt>& records, bool batch, bool json,
                const Embeddings* emb = nullptr);

void RunPartparse(const PartparseOptions& options);

}  // namespace gh::parse
