// The project's one UTF-8 codec: NPZ string arrays (UCS-4 on disk), the MiniLM tokenizer, prompts.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

namespace gh::io {

constexpr char32_t kReplacementChar = 0xFFFD;

// Decodes UTF-8 by Unicode Table 3-7: stray continuation bytes, truncated or overlong sequences, surrogates
// and code points above U+10FFFF each become U+FFFD, one per maximal invalid subpart as Python's
// errors="replace" does. Returns how many were replaced: 0 means the input was valid UTF-8.
size_t DecodeUtf8(std::string_view utf8, std::u32string& out);
std::u32string DecodeUtf8(std::string_view utf8);

// Appends the UTF-8 bytes of one code point; lone surrogates and values past U+10FFFF become U+FFFD.
void AppendUtf8(std::string& out, char32_t cp);
std::string EncodeUtf8(std::u32string_view text);

}  // namespace gh::io
