// The rule parser: a table of prompts (tests/parse/prompts.json) with the parts each one moves and, where it
// matters, the exact part texts, appearance, object and contact part; plus lexicon loading and edge cases.
#include "parse/rule_parser.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "io/error.h"

namespace gh::parse {
namespace {

using nlohmann::json;

const RuleParser& Parser() {
    static const RuleParser parser(LoadLexicon(std::string(GH_DATA_DIR) + "/parse/lexicon.json"));
    return parser;
}

std::string ReadText(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

std::string Moving(const ParsedPrompt& p) {
    std::string s;
    for (int i = 0; i < kNumParts; ++i) {
        if (p.part_texts[i] != kDoNothing) s += (s.empty() ? "" : " ") + std::string(kPartNames[i]);
    }
    return s.empty() ? "(none)" : s;
}

TEST(RuleParser, PromptTable) {
    const json table = json::parse(ReadText(std::string(GH_PARSE_TEST_DIR) + "/prompts.json"));
    ASSERT_GE(table.size(), 150u);
    int passed = 0;
    for (const auto& row : table) {
        const std::string prompt = row.at("prompt");
        const ParsedPrompt p = Parser().Parse(prompt);
        std::vector<std::string> problems;
        std::set<std::string> want;
        for (const auto& m : row.at("moving")) want.insert(m.get<std::string>());
        std::string want_s;
        for (const char* name : kPartNames) {
            if (want.count(name)) want_s += (want_s.empty() ? "" : " ") + std::string(name);
        }
        if (want_s.empty()) want_s = "(none)";
        for (const auto& m : want) {
            if (PartIndex(m) < 0) problems.push_back("table names unknown part " + m);
        }
        if (Moving(p) != want_s) problems.push_back("moving {" + Moving(p) + "}, expected {" + want_s + "}");
        if (row.contains("parts")) {
            for (const auto& [part, text] : row["parts"].items()) {
                const int i = PartIndex(part);
                if (i < 0 || p.part_texts[i] != text.get<std::string>())
                    problems.push_back(part + " '" + (i < 0 ? "?" : p.part_texts[i]) + "', expected '" +
                                       text.get<std::string>() + "'");
            }
        }
        auto check = [&](const char* key, const std::string& got) {
            if (row.contains(key) && got != row[key].get<std::string>())
                problems.push_back(std::string(key) + " '" + got + "', expected '" +
                                   row[key].get<std::string>() + "'");
        };
        check("text", p.text);
        check("appearance", p.appearance);
        check("object", p.object);
        check("contact_part", p.contact_part);
        if (!row.contains("object") && !p.object.empty())
            problems.push_back("unexpected object '" + p.object + "'");
        if (!row.contains("appearance") && !p.appearance.empty())
            problems.push_back("unexpected appearance '" + p.appearance + "'");
        if (problems.empty()) {
            ++passed;
        } else {
            std::string msg = "'" + prompt + "':";
            for (const auto& pr : problems) msg += "\n    " + pr;
            ADD_FAILURE() << msg;
        }
    }
    std::cout << "[ prompt table ] " << passed << " / " << table.size() << " prompts pass\n";
}

TEST(RuleParser, EveryPartTextIsNonEmptyAndShort) {
    const json table = json::parse(ReadText(std::string(GH_PARSE_TEST_DIR) + "/prompts.json"));
    for (const auto& row : table) {
        const ParsedPrompt p = Parser().Parse(row.at("prompt").get<std::string>());
        for (const auto& t : p.part_texts) {
            EXPECT_FALSE(t.empty()) << row["prompt"];
            EXPECT_LE(t.size(), 200u) << row["prompt"];
        }
        EXPECT_EQ(p.text.rfind("a person", 0), 0u) << p.text;
        EXPECT_EQ(p.backend, "rules");
    }
}

TEST(RuleParser, SeedExampleIsExact) {
    const ParsedPrompt p = Parser().Parse("Iron Man kicks with his left leg");
    EXPECT_EQ(p.text, "a person kicks with the left leg");
    EXPECT_EQ(p.appearance, "Iron Man");
    const std::array<std::string, kNumParts> want = {
        "do nothing", "do nothing", "do nothing", "do nothing", "kick with the left leg", "do nothing"};
    EXPECT_EQ(p.part_texts, want);
    EXPECT_EQ(p.object, "");
}

TEST(RuleParser, DeterministicAndCaseInsensitive) {
    const ParsedPrompt a = Parser().Parse("A person RAISES his LEFT arm.");
    const ParsedPrompt b = Parser().Parse("a person raises his left arm");
    EXPECT_EQ(a.part_texts, b.part_texts);
    EXPECT_EQ(a.text, b.text);
    EXPECT_EQ(a.part_texts[1], "raise the left arm");
}

TEST(RuleParser, EmptyPromptThrows) {
    EXPECT_THROW(Parser().Parse(""), InputError);
    EXPECT_THROW(Parser().Parse("  ,. ;"), InputError);
}

TEST(RuleParser, UnknownWordsMoveNothing) {
    const ParsedPrompt p = Parser().Parse("a person contemplates the universe");
    EXPECT_EQ(Moving(p), "(none)");
    EXPECT_EQ(p.text, "a person contemplates the universe");
}

TEST(PartparseLexicon, Inflections) {
    EXPECT_EQ(ThirdPerson("raise"), "raises");
    EXPECT_EQ(ThirdPerson("touch"), "touches");
    EXPECT_EQ(ThirdPerson("carry"), "carries");
    EXPECT_EQ(ThirdPerson("do"), "does");
    const auto f = RegularForms("wave");
    EXPECT_EQ(f, (std::vector<std::string>{"wave", "waves", "waving", "waved"}));
    const auto* heads = Parser().lexicon().HeadsOf("ran");
    ASSERT_NE(heads, nullptr);
    EXPECT_EQ((*heads)[0], "run");
}

TEST(PartparseLexicon, BadFilesNameTheField) {
    try {
        ParseLexicon("{", "lex.json");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "lex.json");
    }
    try {
        ParseLexicon(R"({"part_words": {"hand": {"part": "wing"}}, "sides": {}, "verbs": {}})", "lex.json");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.field(), "part_words.hand");
    }
    try {
        ParseLexicon(R"({"part_words": {}, "sides": {}, "verbs": {"kick": {"parts": {"tail": "wag"}}}})",
                     "lex.json");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.field(), "verbs.kick.parts.tail");
    }
    EXPECT_THROW(LoadLexicon("/nonexistent/lexicon.json"), InputError);
}

TEST(PartparseLexicon, AWordAddedToTheFileIsUsed) {
    // docs/tools/partparse.md "How to add words": a new verb with its default parts.
    json lex = json::parse(ReadText(std::string(GH_DATA_DIR) + "/parse/lexicon.json"));
    lex["verbs"]["facepalm"] = {
        {"parts", {{"right_arm", "put the right hand on the face"}, {"head", "lower the head"}}}};
    const RuleParser parser(ParseLexicon(lex.dump(), "test"));
    const ParsedPrompt p = parser.Parse("Batman facepalms");
    EXPECT_EQ(p.part_texts[2], "put the right hand on the face");
    EXPECT_EQ(p.part_texts[0], "lower the head");
    EXPECT_EQ(p.appearance, "Batman");
}

}  // namespace
}  // namespace gh::parse
