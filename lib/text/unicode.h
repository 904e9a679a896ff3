// The small part of Unicode the BERT tokenizer needs beyond the UTF-8 codec (io/utf8.h): the character
// classes and mappings of HuggingFace's BertNormalizer / BertPreTokenizer (tokenizers' "fast" BERT
// tokenizer).
//
// Tables are generated from Python's unicodedata (scripts/make_unicode_tables.py → unicode_tables.inc).
// Limits: unassigned code points (category Cn) are kept, not removed as control characters; lower-casing maps
// single code points only (no special casing; U+0130 'İ' never reaches it because NFD strips its dot first).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace gh::text {

bool IsBertWhitespace(char32_t cp);   // \t \n \r and Unicode White_Space (after control removal: Zs, Zl, Zp)
bool IsBertControl(char32_t cp);      // categories Cc, Cf, Co except \t \n \r
bool IsBertPunctuation(char32_t cp);  // ASCII 33–47, 58–64, 91–96, 123–126 and categories P*
bool IsNonspacingMark(char32_t cp);   // category Mn
bool IsCjkIdeograph(char32_t cp);     // BERT's "Chinese character" blocks (CJK Unified + Compatibility)

char32_t ToLower(char32_t cp);
// Appends cp's canonical decomposition (NFD) with non-spacing marks removed: "é" → "e", "ﬀ" stays (that is a
// compatibility decomposition), a lone combining mark → nothing, a Hangul syllable → its jamo.
void AppendStripAccents(char32_t cp, std::u32string& out);

}  // namespace gh::text
