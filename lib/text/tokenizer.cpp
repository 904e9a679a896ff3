#include "text/tokenizer.h"

#include <algorithm>

#include "io/error.h"
#include "io/file.h"
#include "io/utf8.h"
#include "text/unicode.h"

namespace gh::text {

WordPieceTokenizer WordPieceTokenizer::FromVocabFile(const std::string& path) {
    const std::string bytes = io::ReadFileBytes(path);
    std::vector<std::string> tokens;
    size_t pos = 0;
    while (pos < bytes.size()) {
        size_t end = bytes.find('\n', pos);
        if (end == std::string::npos) end = bytes.size();
        std::string line = bytes.substr(pos, end - pos);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        tokens.push_back(std::move(line));
        pos = end + 1;
    }
    return FromTokens(std::move(tokens), path);
}

WordPieceTokenizer WordPieceTokenizer::FromTokens(std::vector<std::string> tokens,
                                                  const std::string& source) {
    WordPieceTokenizer t;
    t.tokens_ = std::move(tokens);
    t.ids_.reserve(t.tokens_.size());
    for (size_t i = 0; i < t.tokens_.size(); ++i) {
        // The first occurrence wins, so an accidental duplicate line cannot shift the special tokens.
        t.ids_.emplace(t.tokens_[i], static_cast<int32_t>(i));
    }
    auto special = [&](const char* name) {
        const int32_t id = t.TokenId(name);
        if (id < 0)
            throw InputError(source, std::string("token '") + name + "'", "is missing from the vocabulary");
        return id;
    };
    t.pad_id_ = special("[PAD]");
    t.unk_id_ = special("[UNK]");
    t.cls_id_ = special("[CLS]");
    t.sep_id_ = special("[SEP]");
    return t;
}

int32_t WordPieceTokenizer::TokenId(const std::string& token) const {
    auto it = ids_.find(token);
    return it == ids_.end() ? -1 : it->second;
}

std::vector<std::string> WordPieceTokenizer::BasicTokenize(std::string_view utf8) const {
    // Steps 1–4 on code points (the order of HuggingFace's BertNormalizer: clean, CJK, accents, lower case).
    const std::u32string decoded = io::DecodeUtf8(utf8);
    std::u32string normalized;
    normalized.reserve(decoded.size());
    std::u32string stripped;
    for (char32_t cp : decoded) {
        if (cp == 0 || cp == io::kReplacementChar || IsBertControl(cp)) continue;
        if (IsBertWhitespace(cp)) {
            normalized.push_back(' ');
            continue;
        }
        if (IsCjkIdeograph(cp)) normalized.push_back(' ');
        stripped.clear();
        AppendStripAccents(cp, stripped);
        for (char32_t c : stripped) normalized.push_back(ToLower(c));
        if (IsCjkIdeograph(cp)) normalized.push_back(' ');
    }
    // Step 5: whitespace separates words; each punctuation character is a word of its own.
    std::vector<std::string> words;
    std::string word;
    auto flush = [&] {
        if (!word.empty()) words.push_back(std::move(word));
        word.clear();
    };
    for (char32_t cp : normalized) {
        if (cp == ' ' || IsBertWhitespace(cp)) {
            flush();
        } else if (IsBertPunctuation(cp)) {
            flush();
            io::AppendUtf8(word, cp);
            flush();
        } else {
            io::AppendUtf8(word, cp);
        }
    }
    flush();
    return words;
}

void WordPieceTokenizer::WordPiece(const std::string& word, std::vector<int32_t>& ids) const {
    // Byte offsets of the character boundaries: pieces may only start and end there.
    std::vector<size_t> bounds;
    for (size_t i = 0; i < word.size(); ++i) {
        if ((static_cast<unsigned char>(word[i]) & 0xC0) != 0x80) bounds.push_back(i);
    }
    const size_t chars = bounds.size();
    bounds.push_back(word.size());
    if (chars > static_cast<size_t>(kMaxCharsPerWord)) {
        ids.push_back(unk_id_);
        return;
    }
    const size_t first = ids.size();
    std::string piece;
    size_t start = 0;
    while (start < chars) {
        size_t end = chars;
        int32_t found = -1;
        while (end > start) {
            piece.assign(start > 0 ? "##" : "");
            piece.append(word, bounds[start], bounds[end] - bounds[start]);
            found = TokenId(piece);
            if (found >= 0) break;
            --end;
        }
        if (found < 0) {
            // One unmatched piece makes the whole word unknown, as in BERT's reference implementation.
            ids.resize(first);
            ids.push_back(unk_id_);
            return;
        }
        ids.push_back(found);
        start = end;
    }
}

std::vector<int32_t> WordPieceTokenizer::Encode(std::string_view utf8, int max_len) const {
    const size_t limit = static_cast<size_t>(std::max(max_len, 2));
    std::vector<int32_t> ids{cls_id_};
    for (const std::string& word : BasicTokenize(utf8)) {
        WordPiece(word, ids);
        if (ids.size() >= limit - 1) break;  // the rest would be truncated anyway
    }
    if (ids.size() > limit - 1) ids.resize(limit - 1);
    ids.push_back(sep_id_);
    return ids;
}

std::vector<std::string> WordPieceTokenizer::Tokens(std::string_view utf8, int max_len) const {
    std::vector<std::string> out;
    for (int32_t id : Encode(utf8, max_len)) out.push_back(tokens_[id]);
    return out;
}

}  // namespace gh::text
