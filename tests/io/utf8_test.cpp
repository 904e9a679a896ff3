// The project's one UTF-8 codec (io/utf8.h), used by the NPZ string arrays and the MiniLM tokenizer.
#include "io/utf8.h"

#include <gtest/gtest.h>

namespace gh::io {
namespace {

size_t CountReplacements(const std::u32string& s) {
    size_t n = 0;
    for (char32_t c : s) n += c == kReplacementChar;
    return n;
}

TEST(Utf8, DecodesValidSequencesOfEveryLength) {
    EXPECT_EQ(DecodeUtf8("a\xC3\xA9\xE4\xB8\x80\xF0\x9F\x91\x8B"),
              (std::u32string{U'a', 0xE9, 0x4E00, 0x1F44B}));
    EXPECT_EQ(EncodeUtf8(DecodeUtf8("caf\xC3\xA9 \xF0\x9F\x91\x8B")), "caf\xC3\xA9 \xF0\x9F\x91\x8B");
}

// The U+FFFD counts are those of Python's bytes.decode("utf-8", errors="replace").
TEST(Utf8, ReplacesInvalidBytesLikePython) {
    EXPECT_EQ(DecodeUtf8("\xFF"), std::u32string{kReplacementChar});
    EXPECT_EQ(DecodeUtf8("a\x80"
                         "b"),
              (std::u32string{U'a', kReplacementChar, U'b'}));
    EXPECT_EQ(CountReplacements(DecodeUtf8("\xE4\xB8")), 1u);          // truncated 3-byte sequence
    EXPECT_EQ(CountReplacements(DecodeUtf8("\xF0\x9F\x98")), 1u);      // truncated 4-byte sequence
    EXPECT_EQ(CountReplacements(DecodeUtf8("\xC0\xAF")), 2u);          // overlong '/'
    EXPECT_EQ(CountReplacements(DecodeUtf8("\xE0\x80\xAF")), 3u);      // overlong, 3 bytes
    EXPECT_EQ(CountReplacements(DecodeUtf8("\xED\xA0\x80")), 3u);      // a UTF-16 surrogate
    EXPECT_EQ(CountReplacements(DecodeUtf8("\xF4\x90\x80\x80")), 4u);  // above U+10FFFF
    EXPECT_EQ(DecodeUtf8("\xE4\xB8"
                         "a"),
              (std::u32string{kReplacementChar, U'a'}));  // resumes at 'a'
    std::string all;
    for (int b = 0; b < 256; ++b) all.push_back(static_cast<char>(b));
    EXPECT_NO_THROW(DecodeUtf8(all));
}

TEST(Utf8, ReturnsTheReplacementCount) {
    std::u32string out;
    EXPECT_EQ(DecodeUtf8("caf\xC3\xA9", out), 0u);
    EXPECT_EQ(out, (std::u32string{U'c', U'a', U'f', 0xE9}));
    // A literal U+FFFD in valid input is not a replacement.
    EXPECT_EQ(DecodeUtf8("\xEF\xBF\xBD", out), 0u);
    EXPECT_EQ(DecodeUtf8("a\xC0\xAF"
                         "b\xE4\xB8",
                         out),
              3u);
    EXPECT_EQ(out.size(), 5u);
}

TEST(Utf8, EncodesOutOfRangeValuesAsReplacement) {
    EXPECT_EQ(EncodeUtf8(std::u32string{0xD800}), "\xEF\xBF\xBD");
    EXPECT_EQ(EncodeUtf8(std::u32string{0x110000}), "\xEF\xBF\xBD");
    EXPECT_EQ(EncodeUtf8(std::u32string{0x10FFFF}), "\xF4\x8F\xBF\xBF");
}

}  // namespace
}  // namespace gh::io
