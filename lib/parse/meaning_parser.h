// The meaning backend of partparse: the rule parser's clauses (subject, role and appearance removal, clause
// splitting, negation, left / right / both, held objects) matched by MiniLM similarity against the action
// inventory (data/motion/actions.json) — the same primitives, compositions and phrasings the corpus is made
// of. A clause whose best match is below the threshold keeps what the rules gave it. docs/tools/partparse.md.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "parse/lexicon.h"
#include "parse/part_motion.h"
#include "parse/parts.h"
#include "parse/rule_parser.h"

namespace gh::parse {

// Chosen on the corpus's train phrasings only: the lowest best threshold of MeaningCalibration's sweep
// (0.54 and 0.55 tie at 85.1%); docs/tools/partparse.md.
inline constexpr double kDefaultMeaningThreshold = 0.54;

struct MeaningOptions {
    std::string actions_path;                     // empty = motion::ResolveActionInventoryPath's search
    std::string minilm_dir;                       // empty = text::ResolveMiniLmDir's search
    double threshold = kDefaultMeaningThreshold;  // least cosine similarity a clause match needs
    double part_margin = 0.1;  // a match agreeing with the clause's part words wins within this margin
    // The part-motion head (parse/part_motion.h) that decides which parts move: empty =
    // ResolvePartMotionPath's search, "none" = the rules and the inventory match alone.
    std::string head_path;
};

// The best inventory match of a text: cosine similarity and what it means.
struct MeaningMatch {
    double score = -1;
    std::string entry;     // primitive or composition id ("left_arm.raise_up", "body.squat")
    std::string phrasing;  // the inventory phrasing it matched (side words removed)
    bool rest = false;     // an explicit rest ("with the arms at the sides")
};

class MeaningParser {
  public:
    // Loads the lexicon (a copy gains the inventory's verbs for clause splitting), the inventory and the
    // MiniLM weights, and embeds every train phrasing once per process (cached by inventory, lexicon and
    // weights). Throws InputError for missing or malformed files.
    MeaningParser(Lexicon lexicon, const MeaningOptions& options);
    ~MeaningParser();
    MeaningParser(MeaningParser&&) noexcept;

    // Throws InputError for an empty prompt; otherwise never fails on text. backend = "meaning".
    ParsedPrompt Parse(std::string_view prompt) const;
    // Several prompts with the clause embeddings batched (the same answers as Parse, faster).
    std::vector<ParsedPrompt> ParseBatch(const std::vector<std::string>& prompts) const;
    // The best match of one phrase (tests, calibration).
    MeaningMatch Match(const std::string& phrase) const;
    // "" when every part text that is not "do nothing" matches an inventory phrasing at the threshold, else
    // the reason naming the first part that does not (the LLM backend's inventory check).
    std::string CheckPartTexts(const ParsedPrompt& parsed) const;
    // The number of embedded inventory phrasings and the seconds embedding them took (0 when cached).
    size_t NumPhrasings() const;
    double EmbedSeconds() const;

    struct Impl;  // opaque: the inventory, the encoder and the embedded phrasings (shared per process)

    bool has_head() const { return head_ != nullptr; }

  private:
    // The head's moving set applied to one parse whose rule clauses are `clauses`: parts it stops become "do
    // nothing", parts it starts get the best-matching inventory primitive of that part over those clauses.
    void ApplyHead(const std::vector<RuleClause>& clauses, ParsedPrompt* parsed) const;

    std::shared_ptr<const Impl> impl_;
    std::shared_ptr<const PartMotionHead> head_;
    MeaningOptions options_;
};

// The threshold sweep on the train phrasings: each train phrasing (side words removed) is matched against the
// inventory without that phrasing (leave one out) — a positive, right when the match names the same parts;
// each lexicon verb whose default parts no inventory entry has is a negative, right when rejected or when its
// match names the same parts. Returns rows (threshold, positives right, negatives right, fraction right).
struct CalibrationRow {
    double threshold = 0;
    int positives = 0, positives_right = 0, negatives = 0, negatives_right = 0;
    double accuracy = 0;
};
std::vector<CalibrationRow> MeaningCalibration(const Lexicon& lexicon, const MeaningOptions& options);

}  // namespace gh::parse
