// UTF-8 encoding shared by the NPZ string arrays (UCS-4 on disk) and the text module.
#pragma once

#include <string>

namespace gh::io {

// Appends the UTF-8 bytes of one code point; lone surrogates and values past U+10FFFF become U+FFFD.
void AppendUtf8(std::string& out, char32_t cp);

}  // namespace gh::io
