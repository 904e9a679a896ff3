#include "text/tokenizer.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "io/error.h"
#include "io/npz.h"
#include "text/minilm.h"

namespace gh::text {
namespace {

using Strings = std::vector<std::string>;

// A tiny vocabulary built in code, so the rules are tested without the model files.
WordPieceTokenizer TinyTokenizer() {
    return WordPieceTokenizer::FromTokens(
        {"[PAD]", "[UNK]", "[CLS]",  "[SEP]", "[MASK]", "a",      "person", "raises", "both",   "arms",
         "un",    "##aff", "##able", "cafe",  "naive",  "resume", ",",      ".",      "!",      "?",
         "'",     "(",     ")",      "-",     "3",      "14",     "##4",    "1",      "000",    "一",
         "个",    "人",    "hello",  "world", "s",      "don",    "t",      "grosse", "straße", "ærø",
         "ø",     "##re",  "ab",     "##cd",  "de",     "ef",     "x",      "é"});
}

Strings Wrap(Strings words) {
    words.insert(words.begin(), "[CLS]");
    words.push_back("[SEP]");
    return words;
}

TEST(Tokenizer, EmptyAndBlankGiveClsSep) {
    const auto t = TinyTokenizer();
    EXPECT_EQ(t.Tokens(""), Wrap({}));
    EXPECT_EQ(t.Tokens(" \t\n\r  \xC2\xA0\xE3\x80\x80"), Wrap({}));
    EXPECT_EQ(t.Encode(""), (std::vector<int32_t>{t.cls_id(), t.sep_id()}));
}

TEST(Tokenizer, LowerCasesAndStripsAccents) {
    const auto t = TinyTokenizer();
    EXPECT_EQ(t.Tokens("A Person RAISES Both ARMS"), Wrap({"a", "person", "raises", "both", "arms"}));
    EXPECT_EQ(t.Tokens("Caf\xC3\xA9 NA\xC3\x8FVE r\xC3\xA9sum\xC3\xA9"), Wrap({"cafe", "naive", "resume"}));
    // A decomposed accent (e + U+0301) gives the same token as the precomposed one.
    EXPECT_EQ(t.Tokens("cafe\xCC\x81"), Wrap({"cafe"}));
    // "é" itself is in this vocabulary but accents are stripped first, so it can never be produced.
    EXPECT_EQ(t.Tokens("\xC3\xA9"), Wrap({"[UNK]"}));
    // Letters without a canonical decomposition are only lower-cased: Æ Ø stay, ß stays.
    EXPECT_EQ(t.Tokens("\xC3\x86R\xC3\x98 \xC3\x98RE STRA\xC3\x9F"
                       "E"),
              Wrap({"ærø", "ø", "##re", "straße"}));
}

TEST(Tokenizer, SplitsPunctuation) {
    const auto t = TinyTokenizer();
    EXPECT_EQ(t.Tokens("hello,world!"), Wrap({"hello", ",", "world", "!"}));
    EXPECT_EQ(t.Tokens("(a)-a?"), Wrap({"(", "a", ")", "-", "a", "?"}));
    EXPECT_EQ(t.Tokens("don't"), Wrap({"don", "'", "t"}));
    // Unicode punctuation (an em dash, curly quotes) splits too but is not in this vocabulary.
    EXPECT_EQ(t.Tokens("a\xE2\x80\x94"
                       "a \xE2\x80\x9C"
                       "a"),
              Wrap({"a", "[UNK]", "a", "[UNK]", "a"}));
}

TEST(Tokenizer, Numbers) {
    const auto t = TinyTokenizer();
    EXPECT_EQ(t.Tokens("3.14 1,000 15"), Wrap({"3", ".", "14", "1", ",", "000", "[UNK]"}));
    EXPECT_EQ(t.Tokens("3.144"), Wrap({"3", ".", "14", "##4"}));
}

TEST(Tokenizer, WordPieceGreedyLongestMatch) {
    const auto t = TinyTokenizer();
    EXPECT_EQ(t.Tokens("unaffable"), Wrap({"un", "##aff", "##able"}));
    // One piece that cannot be matched makes the whole word [UNK], not just the tail.
    EXPECT_EQ(t.Tokens("unaffablez"), Wrap({"[UNK]"}));
    EXPECT_EQ(t.Tokens("abcd"), Wrap({"ab", "##cd"}));
}

TEST(Tokenizer, OverlongWordIsUnknown) {
    const auto t = TinyTokenizer();
    // A word of exactly 100 characters is still split into pieces; one of 102 becomes [UNK] unsplit.
    std::string ok = "ab";
    for (int i = 0; i < 49; ++i) ok += "cd";
    ASSERT_EQ(ok.size(), 100u);
    EXPECT_EQ(t.Tokens(ok).size(), 2u + 50u);
    EXPECT_EQ(t.Tokens(ok + "cd"), Wrap({"[UNK]"}));  // 102 characters
    // The limit counts characters, not bytes: 60 two-byte characters (120 bytes) are one 60-character word.
    std::string accents;
    for (int i = 0; i < 60; ++i) accents += "\xC3\xA9";
    EXPECT_EQ(t.BasicTokenize(accents), Strings{std::string(60, 'e')});
}

TEST(Tokenizer, CjkCharactersAreSingleTokens) {
    const auto t = TinyTokenizer();
    EXPECT_EQ(t.Tokens("\xE4\xB8\x80\xE4\xB8\xAA\xE4\xBA\xBA"), Wrap({"一", "个", "人"}));
    EXPECT_EQ(t.Tokens("a\xE4\xBA\xBA"
                       "a"),
              Wrap({"a", "人", "a"}));
    // Hiragana is not split character by character (BERT's rule covers CJK ideographs only).
    EXPECT_EQ(t.BasicTokenize("\xE3\x81\x82\xE3\x81\x84"), Strings{"\xE3\x81\x82\xE3\x81\x84"});
}

TEST(Tokenizer, WhitespaceAndControlCharacters) {
    const auto t = TinyTokenizer();
    // Tabs, newlines, NBSP, em and ideographic spaces separate words; control and format characters (here
    // \x01, DEL, a soft hyphen, a zero-width space, a BOM) vanish without splitting the word.
    EXPECT_EQ(t.BasicTokenize("a\tb\nc\r\nd\xC2\xA0"
                              "e\xE2\x80\x83"
                              "f\xE3\x80\x80g"),
              (Strings{"a", "b", "c", "d", "e", "f", "g"}));
    EXPECT_EQ(t.Tokens("d\x01"
                       "e e\x7F"
                       "f a\xC2\xAD"
                       "b\xE2\x80\x8B"
                       "cd x\xEF\xBB\xBF"),
              Wrap({"de", "ef", "ab", "##cd", "x"}));
    EXPECT_EQ(t.Tokens(std::string("a\0a", 3)), Wrap({"[UNK]"}));  // NUL removed: "aa" is not in the vocab
}

TEST(Tokenizer, InvalidUtf8IsDroppedNotFatal) {
    const auto t = TinyTokenizer();
    EXPECT_EQ(t.Tokens("ab\xFF"
                       "cd"),
              Wrap({"ab", "##cd"}));
    EXPECT_EQ(t.Tokens("hello \xE4\xB8"), Wrap({"hello"}));  // truncated at the end
    EXPECT_EQ(t.Tokens("\xC0\xAF"
                       "a \xED\xA0\x80"),
              Wrap({"a"}));  // overlong, surrogate
    std::string garbage;
    for (int i = 0; i < 4096; ++i) garbage.push_back(static_cast<char>((i * 7919) & 0xFF));
    const auto ids = t.Encode(garbage);
    EXPECT_LE(ids.size(), 256u);
    EXPECT_EQ(ids.front(), t.cls_id());
    EXPECT_EQ(ids.back(), t.sep_id());
}

TEST(Tokenizer, TruncatesKeepingSepLast) {
    const auto t = TinyTokenizer();
    std::string text;
    for (int i = 0; i < 300; ++i) text += "a person ";
    const auto ids = t.Encode(text);
    ASSERT_EQ(ids.size(), 256u);
    EXPECT_EQ(ids.front(), t.cls_id());
    EXPECT_EQ(ids.back(), t.sep_id());
    EXPECT_EQ(ids[1], t.TokenId("a"));
    EXPECT_EQ(ids[254], t.TokenId("person"));  // 254 word tokens survive
    EXPECT_EQ(t.Encode(text, 5), (std::vector<int32_t>{t.cls_id(), t.TokenId("a"), t.TokenId("person"),
                                                       t.TokenId("a"), t.sep_id()}));
    EXPECT_EQ(t.Encode(text, 0), (std::vector<int32_t>{t.cls_id(), t.sep_id()}));
    // Exactly 254 word tokens fit without truncation.
    std::string fits;
    for (int i = 0; i < 127; ++i) fits += "a person ";
    EXPECT_EQ(t.Encode(fits).size(), 256u);
    EXPECT_EQ(t.Encode(fits).back(), t.sep_id());
}

TEST(Tokenizer, VocabularyNeedsSpecialTokens) {
    EXPECT_THROW(WordPieceTokenizer::FromTokens({"[PAD]", "[UNK]", "[CLS]"}, "v.txt"), InputError);
    try {
        WordPieceTokenizer::FromTokens({"[PAD]", "[CLS]", "[SEP]"}, "v.txt");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(std::string(e.what()), "v.txt: token '[UNK]' is missing from the vocabulary");
    }
    EXPECT_THROW(WordPieceTokenizer::FromVocabFile("/nonexistent/vocab.txt"), InputError);
}

// ---- The real BERT-base-uncased vocabulary (needs `make deps`).

std::string WeightsDir() {
    try {
        return ResolveMiniLmDir("");
    } catch (const Error& e) {
        ADD_FAILURE() << e.what() << " — the MiniLM tests need the weights: run `make deps`";
        return "";
    }
}

TEST(TokenizerVocab, MatchesHuggingFaceOnGoldenSentences) {
    const std::string dir = WeightsDir();
    if (dir.empty()) return;
    const auto t = WordPieceTokenizer::FromVocabFile(dir + "/vocab.txt");
    EXPECT_EQ(t.vocab_size(), 30522);
    EXPECT_EQ(t.cls_id(), 101);
    EXPECT_EQ(t.sep_id(), 102);
    EXPECT_EQ(t.unk_id(), 100);
    const io::Npz golden = io::ReadNpz(std::string(GH_TEST_DATA) + "/text/minilm_golden.npz");
    const auto sentences = golden.Get("sentences").Strings();
    const auto ids = golden.GetInts("ids");
    const auto lengths = golden.GetInts("lengths");
    ASSERT_EQ(sentences.size(), lengths.size());
    size_t offset = 0;
    for (size_t i = 0; i < sentences.size(); ++i) {
        const std::vector<int32_t> expected(ids.begin() + offset, ids.begin() + offset + lengths[i]);
        offset += lengths[i];
        EXPECT_EQ(t.Encode(sentences[i]), expected) << "sentence " << i << ": " << sentences[i];
    }
    EXPECT_EQ(offset, ids.size());
}

TEST(TokenizerVocab, KnownTokenisations) {
    const std::string dir = WeightsDir();
    if (dir.empty()) return;
    const auto t = WordPieceTokenizer::FromVocabFile(dir + "/vocab.txt");
    EXPECT_EQ(t.Tokens("a person raises both arms"), Wrap({"a", "person", "raises", "both", "arms"}));
    EXPECT_EQ(t.Tokens("Tokenization!"), Wrap({"token", "##ization", "!"}));
    EXPECT_EQ(t.Tokens("caf\xC3\xA9"), Wrap({"cafe"}));
}

}  // namespace
}  // namespace gh::text
