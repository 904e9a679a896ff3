// BERT-base-uncased WordPiece tokenizer, as HuggingFace's BertTokenizer(Fast) with do_lower_case=True runs it
// for all-MiniLM-L6-v2 (docs/text.md):
//   1. clean text: drop NUL, U+FFFD and control/format characters; every whitespace character → ' '
//   2. put spaces around CJK ideographs, so each becomes its own word
//   3. strip accents: canonical decomposition (NFD), then drop non-spacing marks ("café" → "cafe")
//   4. lower-case
//   5. split on whitespace, then split off every punctuation character as its own word
//   6. WordPiece: greedy longest-match-first with "##" continuations; a word longer than 100 characters or
//   with
//      an unmatched piece becomes [UNK]
//   7. [CLS] tokens… [SEP], truncated to max_len tokens ([SEP] stays last)
// Invalid UTF-8 never throws: bad bytes decode to U+FFFD, which step 1 removes.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

namespace gh::text {

class WordPieceTokenizer {
  public:
    static constexpr int kMaxCharsPerWord = 100;
    static constexpr int kDefaultMaxLen = 256;

    // Reads a BERT vocab.txt (one token per line, id = line number). Throws InputError naming the file when
    // it cannot be read or lacks one of [PAD] [UNK] [CLS] [SEP].
    static WordPieceTokenizer FromVocabFile(const std::string& path);
    // Builds from tokens in id order (tests); same checks, `source` names it in errors.
    static WordPieceTokenizer FromTokens(std::vector<std::string> tokens,
                                         const std::string& source = "vocab");

    // Token ids with [CLS] and [SEP], at most max(max_len, 2) of them.
    std::vector<int32_t> Encode(std::string_view utf8, int max_len = kDefaultMaxLen) const;
    // The same tokens as strings ("[CLS]", "play", "##ing", …), for tests and debugging.
    std::vector<std::string> Tokens(std::string_view utf8, int max_len = kDefaultMaxLen) const;
    // Steps 1–5: the normalised words, before WordPiece.
    std::vector<std::string> BasicTokenize(std::string_view utf8) const;

    int32_t TokenId(const std::string& token) const;  // -1 when absent
    const std::string& Token(int32_t id) const { return tokens_.at(id); }
    int32_t vocab_size() const { return static_cast<int32_t>(tokens_.size()); }
    int32_t cls_id() const { return cls_id_; }
    int32_t sep_id() const { return sep_id_; }
    int32_t unk_id() const { return unk_id_; }
    int32_t pad_id() const { return pad_id_; }

  private:
    // Appends the WordPiece ids of one normalised word.
    void WordPiece(const std::string& word, std::vector<int32_t>& ids) const;

    std::vector<std::string> tokens_;
    std::unordered_map<std::string, int32_t> ids_;
    int32_t cls_id_ = -1, sep_id_ = -1, unk_id_ = -1, pad_id_ = -1;
};

}  // namespace gh::text
