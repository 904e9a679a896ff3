#include "text/unicode.h"

#include <algorithm>
#include <iterator>

#include "io/utf8.h"

namespace gh::text {

namespace detail {

struct CodeRange {
    char32_t first;
    char32_t last;
};
struct CodeMap {
    char32_t from;
    char32_t to;
};
struct CodeStrip {
    char32_t from;
    char32_t to[3];
};

#include "text/unicode_tables.inc"

template <size_t N>
bool InRanges(const CodeRange (&table)[N], char32_t cp) {
    const CodeRange* end = table + N;
    const CodeRange* it =
        std::upper_bound(table, end, cp, [](char32_t c, const CodeRange& r) { return c < r.first; });
    return it != table && cp <= std::prev(it)->last;
}

}  // namespace detail

bool IsBertWhitespace(char32_t cp) {
    switch (cp) {
        case 0x09:
        case 0x0A:
        case 0x0B:
        case 0x0C:
        case 0x0D:
        case 0x20:
        case 0x85:
        case 0xA0:
        case 0x1680:
        case 0x2028:
        case 0x2029:
        case 0x202F:
        case 0x205F:
        case 0x3000:
            return true;
        default:
            return cp >= 0x2000 && cp <= 0x200A;
    }
}

bool IsBertControl(char32_t cp) {
    if (cp == '\t' || cp == '\n' || cp == '\r') return false;
    return detail::InRanges(detail::kControl, cp);
}

bool IsBertPunctuation(char32_t cp) {
    // BERT counts all non-alphanumeric printable ASCII as punctuation, also $ + < = > ^ ` | ~ (category S*).
    if ((cp >= 33 && cp <= 47) || (cp >= 58 && cp <= 64) || (cp >= 91 && cp <= 96) ||
        (cp >= 123 && cp <= 126))
        return true;
    return cp >= 0x80 && detail::InRanges(detail::kPunctuation, cp);
}

bool IsNonspacingMark(char32_t cp) { return cp >= 0x300 && detail::InRanges(detail::kNonspacingMark, cp); }

bool IsCjkIdeograph(char32_t cp) {
    return (cp >= 0x4E00 && cp <= 0x9FFF) || (cp >= 0x3400 && cp <= 0x4DBF) ||
           (cp >= 0x20000 && cp <= 0x2A6DF) || (cp >= 0x2A700 && cp <= 0x2B73F) ||
           (cp >= 0x2B740 && cp <= 0x2B81F) || (cp >= 0x2B820 && cp <= 0x2CEAF) ||
           (cp >= 0xF900 && cp <= 0xFAFF) || (cp >= 0x2F800 && cp <= 0x2FA1F);
}

char32_t ToLower(char32_t cp) {
    if (cp < 0x80) return (cp >= 'A' && cp <= 'Z') ? cp + 32 : cp;
    const auto* begin = std::begin(detail::kLower);
    const auto* end = std::end(detail::kLower);
    const auto* it =
        std::lower_bound(begin, end, cp, [](const detail::CodeMap& m, char32_t c) { return m.from < c; });
    return (it != end && it->from == cp) ? it->to : cp;
}

void AppendStripAccents(char32_t cp, std::u32string& out) {
    if (cp < 0xC0) {
        out.push_back(cp);
        return;
    }
    if (cp >= 0xAC00 && cp <= 0xD7A3) {
        // Hangul syllables decompose algorithmically (Unicode §3.12) into leading, vowel and trailing jamo.
        const char32_t s = cp - 0xAC00;
        out.push_back(0x1100 + s / 588);
        out.push_back(0x1161 + (s % 588) / 28);
        if (s % 28 != 0) out.push_back(0x11A7 + s % 28);
        return;
    }
    const auto* begin = std::begin(detail::kStripAccents);
    const auto* end = std::end(detail::kStripAccents);
    const auto* it =
        std::lower_bound(begin, end, cp, [](const detail::CodeStrip& m, char32_t c) { return m.from < c; });
    if (it != end && it->from == cp) {
        for (char32_t c : it->to)
            if (c != 0) out.push_back(c);
        return;
    }
    if (!IsNonspacingMark(cp)) out.push_back(cp);
}

}  // namespace gh::text
