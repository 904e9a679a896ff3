// The default, deterministic partparse backend: lexicon rules, no network (seed 000 stage 1 without an LLM).
#pragma once

#include <string_view>

#include "parse/lexicon.h"
#include "parse/parts.h"

namespace gh::parse {

class RuleParser {
  public:
    explicit RuleParser(Lexicon lexicon) : lex_(std::move(lexicon)) {}
    // Never fails on text: unknown words simply move no part. Throws InputError for an empty prompt.
    ParsedPrompt Parse(std::string_view prompt) const;
    const Lexicon& lexicon() const { return lex_; }

  private:
    Lexicon lex_;
};

}  // namespace gh::parse
