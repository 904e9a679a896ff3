// The meaning backend: the hand-written free-form prompts (tests/parse/freeform_prompts.json, set A,
// freeform_prompts_b.json, set B, and freeform_prompts_c.json, set C; none shares a sentence with
// data/motion/actions.json or with another set: check_freeform_overlap.py), and set D,
// freeform_prompts_d.json (held out until its one measurement, a development set since), scored for the set
// of moving parts (set E, freeform_prompts_e.json, measured once blind; its floor is what the code met), the
// explicit-rest and side rules, the LLM inventory check, and the threshold sweep on the train phrasings.
#include "parse/meaning_parser.h"

#include <gtest/gtest.h>

#include <chrono>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "io/error.h"
#include "parse/rule_parser.h"
#include "text/minilm.h"

namespace gh::parse {
namespace {

using nlohmann::json;

Lexicon TheLexicon() { return LoadLexicon(std::string(GH_DATA_DIR) + "/parse/lexicon.json"); }

bool HaveWeights() {
    try {
        text::ResolveMiniLmDir("");
        return true;
    } catch (const Error&) {
        return false;
    }
}

// The rules and the inventory match alone (no part-motion head): what the rule tests below pin down.
const MeaningParser& Parser() {
    static const MeaningParser parser(TheLexicon(), [] {
        MeaningOptions o;
        o.head_path = "none";
        return o;
    }());
    return parser;
}

// The default backend: the match, then the part-motion head's moving set (parse/part_motion.h).
const MeaningParser& HeadParser() {
    static const MeaningParser parser(TheLexicon(), MeaningOptions{});
    return parser;
}

std::set<std::string> Moving(const ParsedPrompt& p) {
    std::set<std::string> s;
    for (int i = 0; i < kNumParts; ++i) {
        if (p.part_texts[i] != kDoNothing) s.insert(kPartNames[i]);
    }
    return s;
}

std::string Str(const std::set<std::string>& s) {
    std::string out;
    for (const auto& x : s) out += (out.empty() ? "" : " ") + x;
    return "{" + out + "}";
}

json Table(const std::string& name) {
    std::ifstream in(std::string(GH_PARSE_TEST_DIR) + "/" + name);
    std::stringstream ss;
    ss << in.rdbuf();
    return json::parse(ss.str());
}

// The fraction of a free-form set whose moving-part set is right (every miss and both backends printed).
double FreeFormAccuracy(const std::string& name, const MeaningParser& parser = Parser()) {
    const json table = Table(name);
    EXPECT_GE(table.size(), 50u) << name;
    std::vector<std::string> prompts;
    for (const auto& row : table) prompts.push_back(row.at("prompt"));
    const auto t0 = std::chrono::steady_clock::now();
    const auto got = parser.ParseBatch(prompts);
    const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const RuleParser rules(TheLexicon());
    int right = 0, rules_right = 0;
    for (size_t i = 0; i < table.size(); ++i) {
        std::set<std::string> want;
        for (const auto& m : table[i].at("moving")) want.insert(m.get<std::string>());
        const bool ok = Moving(got[i]) == want;
        right += ok;
        rules_right += Moving(rules.Parse(prompts[i])) == want;
        if (!ok)
            std::cout << "miss: '" << prompts[i] << "' moving " << Str(Moving(got[i])) << ", expected "
                      << Str(want) << "\n";
        EXPECT_EQ(got[i].text.rfind("a person", 0), 0u) << got[i].text;
    }
    const double acc = double(right) / table.size(), rules_acc = double(rules_right) / table.size();
    std::cout << name << " moving-part sets: meaning" << (parser.has_head() ? " + head " : " ") << right
              << "/" << table.size() << " (" << 100 * acc << "%), rules " << rules_right << "/"
              << table.size() << " (" << 100 * rules_acc << "%); " << secs << " s for " << table.size()
              << " prompts (first call embeds the inventory: " << Parser().NumPhrasings() << " phrasings in "
              << Parser().EmbedSeconds() << " s)\n";
    return acc;
}

// Set A: the development set since the adjunct / absolute-phrase / synonym changes (docs/tools/partparse.md).
TEST(MeaningParser, FreeFormPromptsSetA) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("freeform_prompts.json"), 0.98);  // measured 100% (first measurement 76.9%)
}

// Set B: written before the adjunct changes and measured once after them (81.7%); its misses were then read,
// so since then it is a development set too.
TEST(MeaningParser, FreeFormPromptsSetB) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_b.json"), 0.98);  // measured 100% (first 68.3%, then 81.7%)
}

// Set C: written and committed (b587cf9) before the structure rules of 7a469f1 and before any parser ran on
// it, measured once after them (81.0%, 47/58); its misses were then read for general rules (issue #8), so
// since then it is a development set too. (Set D was the next held-out measure.)
TEST(MeaningParser, FreeFormPromptsSetC) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_c.json"), 0.98);  // measured 100% (58/58; first 81.0%)
}

// Set D: written blind (27f8b51) by someone who read neither the lexicon, the inventory nor the parser,
// before the set C rules; measured once after them (86.7%, 52/60, at b44aa12). Its misses were then read for
// general rules (issue #8), so since then it is a development set too. The next blind measurement was set E.
TEST(MeaningParser, FreeFormPromptsSetD) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_d.json"), 0.98);  // measured 98.3% (59/60; first 86.7%)
}

// Set E: written blind (ad29091) by someone who read neither the lexicon, the inventory nor the parser,
// before the set D rules; measured once after them (85.0%, 51/60, at 76df3f1). The floor is what the code
// meets, not the goal (95%).
TEST(MeaningParser, FreeFormPromptsSetE) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_e.json"), 0.83);  // measured once: 85.0% (51/60)
}

// The default backend, with the part-motion head: sets A–E are part of its training data
// (data/parse/labelled/ README.md), so these are training-set figures; the held-out measure is set F below.
TEST(MeaningParser, FreeFormPromptsWithThePartMotionHead) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    ASSERT_TRUE(HeadParser().has_head());
    for (const char* set : {"freeform_prompts.json", "freeform_prompts_b.json", "freeform_prompts_c.json",
                            "freeform_prompts_d.json", "freeform_prompts_e.json"})
        EXPECT_GE(FreeFormAccuracy(set, HeadParser()), 0.98) << set;
}

// Set F (121 prompts): written blind for the part-motion head's measurement by someone who read neither the
// parser, the lexicon, the inventory nor the training prompts, kept out of the repository until the head was
// committed (94c9fc0), then measured once: 99.2% (120/121) with the head, 86.0% (104/121) the match alone.
// The head retrained with the no-motion prompts (below) gets 96.7% (117/121): the floor is what it meets.
// (24 of its prompts share a sentence with the inventory or another set, so check_freeform_overlap.py does
// not run on it.)
TEST(MeaningParser, FreeFormPromptsSetF) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_f.json", HeadParser()), 0.96);  // 96.7% (first head 99.2%)
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_f.json", Parser()), 0.85);      // the match alone: 86.0%
}

// Sets G (100 prompts, the same written conventions as F) and H (60 prompts labelled by their writer's own
// judgement, without the conventions): both written blind after the head was committed and measured once with
// it (the weights of 94c9fc0). G: 99.0% (99/100), the match alone 86.0%. H: 90.0% (54/60), the match alone
// 81.7%; three of its six misses are the conventions, not the parser (one-knee kneeling and a long step move
// both legs by its writer's judgement). The head retrained with the no-motion prompts: G 97.0%, H 90.0%; the
// floors are what it meets.
TEST(MeaningParser, FreeFormPromptsSetsGAndH) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_g.json", HeadParser()), 0.96);  // 97.0% (first head 99.0%)
    EXPECT_GE(FreeFormAccuracy("freeform_prompts_h.json", HeadParser()), 0.89);  // 90.0% (first head 90.0%)
}

// Text that describes no pose — keyboard mash, placeholders, unrelated sentences, code, other languages, a
// look alone, standing still — moves nothing. Written (78 prompts) by someone who read neither the parser nor
// the training prompts; data/parse/labelled/train_no_motion.json, by another writer, has none of its prompts.
// Before the no-motion training prompts the head moved an arm or a leg for 29 of them (62.8%; the match alone
// 94.9%).
TEST(MeaningParser, NoMotionTextMovesNothing) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(FreeFormAccuracy("no_motion_prompts.json", HeadParser()), 0.95);  // measured 96.2% (75/78)
    EXPECT_GE(FreeFormAccuracy("no_motion_prompts.json", Parser()), 0.93);      // the match alone: 94.9%
}

// The fraction of an appearance set whose appearance is the labelled spans (joined by ", "), misses printed.
double AppearanceAccuracy(const std::string& name) {
    const json table = Table(name);
    EXPECT_GE(table.size(), 100u) << name;
    int right = 0;
    for (const auto& row : table) {
        std::string want;
        for (const auto& span : row.at("appearance"))
            want += (want.empty() ? "" : ", ") + span.get<std::string>();
        const ParsedPrompt p = Parser().Parse(row.at("prompt").get<std::string>());
        if (p.appearance == want) {
            ++right;
        } else {
            std::cout << "miss: '" << p.prompt << "' appearance '" << p.appearance << "', expected '" << want
                      << "' (text '" << p.text << "')\n";
        }
    }
    std::cout << name << ": appearance right for " << right << "/" << table.size() << "\n";
    return double(right) / table.size();
}

// The appearance (the default backend's: the rules, with the inventory's verbs) is the subject's look as
// typed, never the action: it becomes the subject of sdsrefine's prompt. Both sets were written by people who
// read neither the parser nor the lexicon, labelled with spans copied as typed (a generic subject is dropped
// from the look it wears: "someone in a hoodie" -> "in a hoodie"). Set A (120) then guided the rules for
// verbs the lexicon lacks ("a clown juggles three balls"): 75.8% before them. Set B (100) was written after
// them and measured once: 72.0% before, 94.0% after.
TEST(MeaningParser, AppearanceIsTheSubjectsLook) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    EXPECT_GE(AppearanceAccuracy("appearance_prompts.json"), 0.94);    // measured 95.0% (114/120)
    EXPECT_GE(AppearanceAccuracy("appearance_prompts_b.json"), 0.93);  // measured once: 94.0% (94/100)
}

TEST(MeaningParser, ExplicitRestsSidesAndNegation) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    auto moving = [](const std::string& p) { return Str(Moving(Parser().Parse(p))); };
    EXPECT_EQ(moving("a man bends his right knee with his arms at his sides"), "{right_leg}");
    EXPECT_EQ(moving("stand still with the arms relaxed"), "{}");
    EXPECT_EQ(moving("raise your left arm"), "{left_arm}");
    EXPECT_EQ(moving("raise your right arm"), "{right_arm}");
    EXPECT_EQ(moving("Spiderman puts both hands on his hips"), "{left_arm right_arm}");
    EXPECT_EQ(moving("balance on the left leg"), "{right_leg}");
    EXPECT_EQ(moving("jump without moving the arms"), "{left_leg right_leg}");
    // Standing on a side lifts the other; one side word takes one arm of a two-arm action; an adjunct says
    // where, not what moves; an absolute phrase is a "with" phrase.
    EXPECT_EQ(moving("stand on your right foot"), "{left_leg}");
    EXPECT_EQ(moving("he flexes his left biceps"), "{left_arm}");
    EXPECT_EQ(moving("a man points at the moon"), "{right_arm}");
    EXPECT_EQ(moving("a woman waits, her arms hanging loosely"), "{}");
    const ParsedPrompt p = Parser().Parse("Iron Man raises his left arm");
    EXPECT_EQ(p.appearance, "Iron Man");
    EXPECT_EQ(p.text, "a person raises the left arm");
    EXPECT_EQ(p.part_texts[1], "raise the left arm");
    EXPECT_EQ(p.backend, "meaning");
    EXPECT_THROW(Parser().Parse("  "), InputError);
}

// The structural rules behind the free-form figures (docs/tools/partparse.md), each on a sentence of its own.
TEST(MeaningParser, UnknownVerbsContactVerbsOneLegAndActiveWords) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    auto moving = [](const std::string& p) { return Str(Moving(Parser().Parse(p))); };
    // A verb neither vocabulary knows ends the subject when the body is its object, and reads as what the
    // named parts do; a prompt that opens with a part has no subject.
    EXPECT_EQ(moving("a tall nurse idles with her left hand on her hip"), "{left_arm}");
    EXPECT_EQ(Parser().Parse("a tall nurse idles with her left hand on her hip").appearance, "a tall nurse");
    EXPECT_EQ(moving("hands on hips, glancing to the right"), "{head left_arm right_arm}");
    // Touching a part moves the hand, not the part touched.
    EXPECT_EQ(moving("someone rubs his neck"), "{right_arm}");
    EXPECT_EQ(moving("she pats her belly with her left hand"), "{left_arm}");
    // Standing on one (unnamed) foot: the leg another clause lifts, else the default.
    EXPECT_EQ(moving("he stands on one foot, the left knee raised"), "{left_leg}");
    EXPECT_EQ(moving("stand on one foot"), "{right_leg}");
    // A rest phrasing never stands for a text with an active word it lacks.
    EXPECT_EQ(moving("jump with the arms up"), "{left_arm left_leg right_arm right_leg}");
    // One side word names one leg of a whole-body composition, mirrored when it leads with the other.
    EXPECT_EQ(moving("she takes a step forward with the left foot"), "{left_leg}");
    EXPECT_EQ(Parser().Parse("she takes a step forward with the left foot").part_texts[4],
              "step forward with the left leg");
    // "holds her balance" keeps a posture; it holds no object.
    const ParsedPrompt b = Parser().Parse("she holds her balance on the right leg");
    EXPECT_EQ(Str(Moving(b)), "{left_leg}");
    EXPECT_EQ(b.object, "");
}

// The general rules read off set C's misses (docs/tools/partparse.md), each on a wording of its own.
TEST(MeaningParser, PosturesPlacesSidesAndVerbClasses) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    auto moving = [](const std::string& p) { return Str(Moving(Parser().Parse(p))); };
    // An unknown verb moves the parts it takes as its object; a "with" phrase that says nothing of its
    // parts means nothing.
    EXPECT_EQ(moving("a boxer rolls his shoulders"), "{left_arm right_arm}");
    EXPECT_EQ(moving("a man poses with his hands"), "{}");
    // A limb held on another part, on a thing or in the air is no rest; a rest is of the parts named.
    EXPECT_EQ(moving("the man leans forward with his hands on the table"), "{left_arm right_arm torso}");
    EXPECT_EQ(moving("a yogi balances on her right leg, hands pressed together"),
              "{left_arm left_leg right_arm}");
    EXPECT_EQ(moving("the athlete pumps both fists in the air"), "{left_arm right_arm}");
    EXPECT_EQ(moving("woman,head down"), "{head}");
    // The jump before "with" is not the arms' raise; "over her head" in a "with" phrase is where the arms
    // are.
    EXPECT_EQ(moving("a ballerina jumps with her arms over her head"),
              "{left_arm left_leg right_arm right_leg}");
    // The limb's side word, not a direction's; "the other foot"; standing on a leg by reflexive or weight.
    EXPECT_EQ(moving("the referee points to the left with his right arm"), "{right_arm}");
    EXPECT_EQ(moving("she props herself up on her left foot"), "{right_leg}");
    EXPECT_EQ(moving("shift your weight onto your right leg and lift the other foot"), "{left_leg}");
    // Purpose clauses; getting about moves the legs only unless the arms are named.
    EXPECT_EQ(moving("he bends over to pick up a box"), "{right_arm torso}");
    EXPECT_EQ(moving("a woman is sprinting down the track"), "{left_leg right_leg}");
    EXPECT_EQ(moving("the soldier marched forward"), "{left_leg right_leg}");
    EXPECT_EQ(moving("someone jogging with arms pumping"), "{left_arm left_leg right_arm right_leg}");
    EXPECT_EQ(moving("he kicks high with his right leg and swings both arms"),
              "{left_arm right_arm right_leg}");
    // A part as the subject; a fronted "with" phrase; a verbless prompt's "with" phrase.
    EXPECT_EQ(moving("his left leg kicks forward"), "{left_leg}");
    EXPECT_EQ(moving("the right arm is raised"), "{right_arm}");
    EXPECT_EQ(moving("with his hands behind his head he looks up"), "{head left_arm right_arm}");
    const ParsedPrompt w = Parser().Parse("a woman with her hands behind her head");
    EXPECT_EQ(Str(Moving(w)), "{left_arm right_arm}");
    EXPECT_EQ(w.appearance, "a woman");
    // The hands as a touching verb's object; holding verbs; never the opposite direction.
    EXPECT_EQ(moving("she rubs her hands together"), "{left_arm right_arm}");
    const ParsedPrompt c = Parser().Parse("a woman cradles a puppy in her arms");
    EXPECT_EQ(Str(Moving(c)), "{left_arm right_arm}");
    EXPECT_EQ(c.object, "puppy");
    EXPECT_EQ(Parser().Parse("he is reaching up to the top shelf").part_texts[2], "raise the right arm");
    EXPECT_EQ(Parser().Parse("hold your left arm across your chest").object, "");
    // Arms at the sides rest whatever the verb; holding a part other than the arm is the hand's act; "a
    // thumbs up" is one hand.
    EXPECT_EQ(moving("the boy holds his arms at his sides and nods"), "{head}");
    EXPECT_EQ(moving("he stands on his left leg and holds his right knee"), "{right_arm right_leg}");
    EXPECT_EQ(moving("the crowd cheers with arms raised"), "{left_arm right_arm}");
    EXPECT_EQ(moving("he gives a thumbs up"), "{right_arm}");
    // A bare verb whose inventory phrasing picks one part: the lexicon's verb where it says more or the
    // inventory's phrasings of the verb disagree; the inventory's otherwise.
    EXPECT_EQ(moving("a man is stretching"), "{left_arm right_arm torso}");
    EXPECT_EQ(moving("a woman turns to the left"), "{torso}");
    EXPECT_EQ(moving("Batman balances"), "{right_leg}");
    // A verb the "with" phrase's match does not explain keeps its whole-body defaults; parts a "with"
    // phrase places on something move when no action matched.
    EXPECT_EQ(moving("Naruto runs with his arms behind him"), "{left_arm left_leg right_arm right_leg}");
    EXPECT_EQ(moving("two hands on the steering wheel"), "{left_arm right_arm}");
    // A lexicon verb the inventory lacks keeps its own defaults (no "kneel down" for lying down); the head
    // stays out of a whole-body bend only.
    EXPECT_EQ(moving("the man is lying down"), "{head left_leg right_leg torso}");
    EXPECT_EQ(moving("he turns around"), "{head left_leg right_leg torso}");
}

// The general rules read off set D's misses (docs/tools/partparse.md), each on wordings of its own.
TEST(MeaningParser, NounActionsReflexivesPivotsAndSloppyText) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    auto moving = [](const std::string& p) { return Str(Moving(Parser().Parse(p))); };
    // A whole-body composition named as a noun ("into a squat") is that composition, whatever the verb.
    EXPECT_EQ(moving("she sinks into a deep squat with her hands on her hips"),
              "{left_arm left_leg right_arm right_leg}");
    EXPECT_EQ(moving("he goes into a squat with both arms held out in front"),
              "{left_arm left_leg right_arm right_leg}");
    EXPECT_EQ(moving("a man drops into a crouch"), "{left_leg right_leg torso}");
    // A reflexive and how ("holds himself still on …") is standing on that leg, never a held object;
    // "on only / just the left foot" is still the foot stood on.
    const ParsedPrompt h = Parser().Parse("he holds himself still on his right foot");
    EXPECT_EQ(Str(Moving(h)), "{left_leg}");
    EXPECT_EQ(h.object, "");
    EXPECT_EQ(moving("he holds himself upright on his left leg, arms out to the sides"),
              "{left_arm right_arm right_leg}");
    EXPECT_EQ(moving("balancing on just her left leg"), "{right_leg}");
    EXPECT_EQ(moving("he stands on only his left foot"), "{right_leg}");
    // Posture verbs; a bend "from the hips / waist" is the torso's; forward is never back.
    EXPECT_EQ(moving("the tired clerk slouches at his desk"), "{torso}");
    EXPECT_EQ(moving("she leans forward from the waist"), "{torso}");
    EXPECT_EQ(moving("tilt forward from the hips"), "{torso}");
    // "off the ground" is where from, not what moves.
    EXPECT_EQ(moving("he leaps off the step"), "{left_leg right_leg}");
    EXPECT_EQ(moving("the kid hops off the curb"), "{left_leg right_leg}");
    // Comma-less text: a bare part after the subject's noun starts the motion.
    EXPECT_EQ(moving("man hands on hips looking down"), "{head left_arm right_arm}");
    EXPECT_EQ(moving("girl arms crossed looking left"), "{head left_arm right_arm}");
    EXPECT_EQ(moving("old man hands clasped behind back"), "{left_arm right_arm}");
    // "rightward" / "leftward" are the sides.
    EXPECT_EQ(moving("he glances leftward"), "{head}");
    EXPECT_EQ(moving("turn your face leftward"), "{head}");
    EXPECT_EQ(moving("he twists his torso rightward"), "{torso}");
    // Comma-less part lists are clauses of their own.
    EXPECT_EQ(moving("left arm forward right arm back"), "{left_arm right_arm}");
    EXPECT_EQ(moving("right hand up left hand on hip"), "{left_arm right_arm}");
    // Arms let down "at / to the sides" are at rest whatever the verb or its match.
    EXPECT_EQ(moving("he lets both arms dangle at his sides"), "{}");
    EXPECT_EQ(moving("a man lets his arms drop to his sides"), "{}");
    // The limb an unknown verb's act is done with moves, not the part it is done to; a thing held on a
    // named hand is that hand's, not a whole-body verb's.
    EXPECT_EQ(moving("a man shades his eyes with his hand"), "{right_arm}");
    EXPECT_EQ(moving("a waiter balances a tray on his right hand"), "{right_arm}");
    EXPECT_EQ(moving("she brushes her hair with her left hand"), "{left_arm}");
    // A bare part saying how it is held after another part is a clause of its own; hopping on one foot is
    // a jump (both legs); the tongue is the head's.
    EXPECT_EQ(moving("standing on one leg arms out"), "{left_arm right_arm right_leg}");
    EXPECT_EQ(moving("a woman in a yellow raincoat hops on her left foot"), "{left_leg right_leg}");
    EXPECT_EQ(moving("a boy sticks his tongue out"), "{head}");
    // Into a posture ends the subject; "keeps himself steady on …" is a stance, not a negation; the face
    // is the head; hands in the lap or the pockets are held there, no rest.
    EXPECT_EQ(moving("she plops down into a squat, hands clasped in front of her"),
              "{left_arm left_leg right_arm right_leg}");
    EXPECT_EQ(moving("he keeps himself steady on his left foot"), "{right_leg}");
    EXPECT_EQ(moving("she turns her face away and crosses her arms"), "{head left_arm right_arm}");
    EXPECT_EQ(moving("man head down hands in lap"), "{head left_arm right_arm}");
    EXPECT_EQ(moving("he stands with his hands in his pockets"), "{left_arm right_arm}");
    // A match that moves none of the parts the clause moves is another action; a lexicon "do …" phrase
    // the match does not name keeps its own parts; verbs of getting about (waddle, stumble, …) walk.
    EXPECT_EQ(moving("she sways her hips"), "{torso}");
    EXPECT_EQ(moving("he is doing jumping jacks"), "{left_arm left_leg right_arm right_leg torso}");
    EXPECT_EQ(moving("a toddler waddles forward"), "{left_leg right_leg}");
    EXPECT_EQ(moving("the man trips and stumbles forward"), "{left_leg right_leg}");
    // A whole-body lexicon verb naming no part keeps its defaults beside another verb's one-part match;
    // "lie" is "lie down".
    EXPECT_EQ(moving("a man sits hunched over"), "{left_leg right_leg torso}");
    EXPECT_EQ(moving("he lies on his back"), "{head left_leg right_leg torso}");
    // Palms together are no rest; a manner adverb is no predicate of a "with" reading; a shortened reading
    // of a part held on something is no rest; standing on both feet's toes is no one-leg stance.
    EXPECT_EQ(moving("a monk sits with his palms together"), "{left_arm left_leg right_arm right_leg}");
    EXPECT_EQ(moving("the man rolls his head slowly"), "{head}");
    EXPECT_EQ(moving("a student rests her head on the desk"), "{head}");
    EXPECT_EQ(moving("a ballerina stands on her toes with arms raised"),
              "{left_arm left_leg right_arm right_leg}");
    // A verb of getting about keeps its legs beside a match that moves none ("pumping his arms").
    EXPECT_EQ(moving("he runs in place pumping his arms"), "{left_arm left_leg right_arm right_leg}");
    // A rest phrasing naming a part never stands for a "with" phrase naming none.
    EXPECT_EQ(moving("the old man shuffles along with a cane"), "{left_leg right_leg}");
    // "on tiptoe(s)" is on the toes of both feet; knuckles are the hands'.
    EXPECT_EQ(moving("she stands on tiptoe"), "{left_leg right_leg}");
    EXPECT_EQ(moving("he cracks his knuckles"), "{left_arm right_arm}");
    // Verb classes: slapping touches (the hand moves), gliding and skating get about.
    EXPECT_EQ(moving("a woman slaps her forehead"), "{right_arm}");
    EXPECT_EQ(moving("the skater glides forward with his hands behind his back"),
              "{left_arm left_leg right_arm right_leg}");
    // A bare part held some way after a verb and its manner is a clause of its own; "over" before a side
    // or part is a preposition.
    EXPECT_EQ(moving("lady leaning forward hands on knees"), "{left_arm right_arm torso}");
    EXPECT_EQ(moving("crouching low arms forward"), "{left_arm left_leg right_arm right_leg torso}");
    EXPECT_EQ(moving("looking over left shoulder"), "{head}");
    // "one hand …, the other …": the other is the other side's limb.
    EXPECT_EQ(moving("one hand on her hip, the other waving"), "{left_arm right_arm}");
    EXPECT_EQ(moving("he lifts one leg and then the other"), "{left_leg right_leg}");
    EXPECT_EQ(moving("she hops from one foot to the other"), "{left_leg right_leg}");
    // "… and ties his shoe": an unknown verb with an object is its own clause, the bend before it stays.
    EXPECT_NE(Parser().Parse("he bends down and ties his shoe").part_texts[3], kDoNothing);
    // "with" and a bare part after the subject's noun is the motion; a verb after a part that is a place
    // starts a clause ("behind head staring": the hands do not stare).
    EXPECT_EQ(moving("Guy with hands behind head staring at the sky."), "{head left_arm right_arm}");
    // A bare part held some way right after a whole-body verb is a clause of its own, as with a comma.
    EXPECT_EQ(moving("man sitting hands on knees"), moving("he sits, hands on knees"));
    EXPECT_EQ(moving("girl standing hands on hips"), "{left_arm right_arm}");
}

TEST(MeaningParser, LlmAnswersCheckedAgainstTheInventory) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    ParsedPrompt p;
    p.part_texts = {"do nothing", "do nothing", "do nothing", "do nothing", "kick with the left leg",
                    "do nothing"};
    EXPECT_EQ(Parser().CheckPartTexts(p), "");
    p.part_texts[0] = "the quarterly tax report";
    const std::string why = Parser().CheckPartTexts(p);
    EXPECT_NE(why.find("head 'the quarterly tax report' matches no action"), std::string::npos) << why;
}

// What a 270M model answered: another part's action, the other side, no verb, the whole prompt echoed.
TEST(MeaningParser, LlmCheckRejectsPartTextsThatAreNotThatPartsAction) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    auto check = [](int part, const std::string& text, const std::string& prompt = "") {
        ParsedPrompt p;
        p.prompt = prompt;
        p.part_texts.fill(kDoNothing);
        p.part_texts[part] = text;
        return Parser().CheckPartTexts(p);
    };
    // Right answers pass, including a leg phrased by the other side and a hand placed on another part.
    EXPECT_EQ(check(0, "look to the left"), "");
    EXPECT_EQ(check(1, "raise the left arm"), "");
    EXPECT_EQ(check(2, "put the right hand on the hip"), "");
    EXPECT_EQ(check(3, "bend forward"), "");
    EXPECT_EQ(check(5, "stand on the left leg"), "");
    EXPECT_EQ(check(4, "kneel on the left knee", "kneel on your left knee"), "");
    EXPECT_EQ(check(2, "wave the right hand", "wave your right hand"), "");  // one clause: not an echo
    auto has = [](const std::string& why, const std::string& what) {
        return why.find(what) != std::string::npos;
    };
    EXPECT_PRED2(has, check(0, "raise the left arm"), "another part's action");
    EXPECT_PRED2(has, check(3, "kick with the left leg"), "another part's action");
    EXPECT_PRED2(has, check(0, "lift the right knee"), "another part's action");
    EXPECT_PRED2(has, check(1, "raise the right arm"), "names the right side");
    EXPECT_PRED2(has, check(4, "kick with the right leg"), "names the right side");
    EXPECT_PRED2(has, check(1, "left arm"), "no verb");
    EXPECT_PRED2(has, check(1, ""), "no verb");
    EXPECT_PRED2(has, check(3, "a person walks forward"), "no verb");
    const std::string prompt = "walk forward and wave your right hand";
    EXPECT_PRED2(has, check(0, prompt, prompt), "echoes the whole prompt");
    EXPECT_PRED2(has, check(2, prompt, prompt), "echoes the whole prompt");
    const std::string why = check(0, "raise the left arm");
    EXPECT_EQ(why.rfind("head 'raise the left arm' matches no action of the inventory for the head", 0), 0u)
        << why;
}

TEST(MeaningParser, ThresholdSweepOnTrainPhrasings) {
    if (!HaveWeights()) GTEST_SKIP() << "MiniLM weights not installed (make deps)";
    const auto rows = MeaningCalibration(TheLexicon(), MeaningOptions{});
    ASSERT_FALSE(rows.empty());
    const CalibrationRow* best = &rows.front();
    for (const auto& r : rows) {
        if (r.accuracy > best->accuracy) best = &r;
        std::cout << "threshold " << r.threshold << ": positives " << r.positives_right << "/" << r.positives
                  << ", negatives " << r.negatives_right << "/" << r.negatives << ", " << r.accuracy << "\n";
    }
    std::cout << "best threshold " << best->threshold << " (" << best->accuracy << ")\n";
    // The committed default is the sweep's best (a plateau: within 0.05 of it).
    EXPECT_NEAR(best->threshold, kDefaultMeaningThreshold, 0.02);
}

}  // namespace
}  // namespace gh::parse
