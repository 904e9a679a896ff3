#include "text/unicode.h"

#include <gtest/gtest.h>

namespace gh::text {
namespace {

TEST(Unicode, CharacterClasses) {
    for (char32_t c : {U'!', U'$', U'+', U'<', U'^', U'`', U'~', U'-', U'\'', char32_t(0x2014),
                       char32_t(0x201C), char32_t(0x3002), char32_t(0xBF), char32_t(0x55A)})
        EXPECT_TRUE(IsBertPunctuation(c)) << std::hex << static_cast<uint32_t>(c);
    for (char32_t c : {U'a', U'0', U' ', char32_t(0xE9), char32_t(0x20AC), char32_t(0x4E00)})
        EXPECT_FALSE(IsBertPunctuation(c)) << std::hex << static_cast<uint32_t>(c);
    for (char32_t c : {char32_t(0x01), char32_t(0x7F), char32_t(0x85), char32_t(0xAD), char32_t(0x200B),
                       char32_t(0xFEFF), char32_t(0xE000)})
        EXPECT_TRUE(IsBertControl(c)) << std::hex << static_cast<uint32_t>(c);
    for (char32_t c : {U'\t', U'\n', U'\r', U'a'}) EXPECT_FALSE(IsBertControl(c));
    for (char32_t c : {U' ', U'\t', char32_t(0xA0), char32_t(0x2003), char32_t(0x3000)})
        EXPECT_TRUE(IsBertWhitespace(c));
    EXPECT_TRUE(IsCjkIdeograph(0x4E00));
    EXPECT_TRUE(IsCjkIdeograph(0x20000));
    EXPECT_FALSE(IsCjkIdeograph(0x3042));  // hiragana is not split by BERT
    EXPECT_FALSE(IsCjkIdeograph(0xAC00));  // nor is Hangul
}

TEST(Unicode, LowerCase) {
    EXPECT_EQ(ToLower(U'A'), U'a');
    EXPECT_EQ(ToLower(0xC6), 0xE6u);      // Æ → æ (no decomposition)
    EXPECT_EQ(ToLower(0x141), 0x142u);    // Ł → ł
    EXPECT_EQ(ToLower(0x178), 0xFFu);     // Ÿ → ÿ
    EXPECT_EQ(ToLower(0x41F), 0x43Fu);    // Cyrillic П → п
    EXPECT_EQ(ToLower(0x393), 0x3B3u);    // Greek Γ → γ
    EXPECT_EQ(ToLower(0xFF21), 0xFF41u);  // full-width Ａ → ａ
    EXPECT_EQ(ToLower(0xDF), 0xDFu);      // ß has no single-code-point lower case change
}

std::u32string Strip(char32_t cp) {
    std::u32string out;
    AppendStripAccents(cp, out);
    return out;
}

TEST(Unicode, StripAccents) {
    EXPECT_EQ(Strip(0xE9), U"e");                      // é
    EXPECT_EQ(Strip(0xC5), U"A");                      // Å
    EXPECT_EQ(Strip(0x17C), U"z");                     // ż (Latin Extended-A)
    EXPECT_EQ(Strip(0x1EC7), U"e");                    // ệ (Latin Extended Additional, two marks)
    EXPECT_EQ(Strip(0x130), U"I");                     // İ
    EXPECT_EQ(Strip(0x3AC), std::u32string{0x3B1});    // ά → α
    EXPECT_EQ(Strip(0x419), std::u32string{0x418});    // Й → И
    EXPECT_EQ(Strip(0x301), U"");                      // a lone combining acute disappears
    EXPECT_EQ(Strip(0xD8), std::u32string{0xD8});      // Ø has no canonical decomposition
    EXPECT_EQ(Strip(0xFB00), std::u32string{0xFB00});  // ﬀ: compatibility only, kept
    EXPECT_EQ(Strip(0xD55C), (std::u32string{0x1112, 0x1161, 0x11AB}));  // 한 → ᄒ ᅡ ᆫ
    EXPECT_EQ(Strip(0xAC00), (std::u32string{0x1100, 0x1161}));          // 가 has no trailing consonant
    EXPECT_EQ(Strip(0xF900), std::u32string{0x8C48});  // CJK compatibility ideograph → unified
}

}  // namespace
}  // namespace gh::text
