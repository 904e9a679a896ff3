#include "parse/meaning_parser.h"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cctype>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <mutex>
#include <set>

#include "io/error.h"
#include "motion/inventory.h"
#include "parse/part_motion.h"
#include "parse/rule_parser.h"
#include "text/minilm.h"

namespace gh::parse {
namespace {

using motion::ActionInventory;
using motion::Side;

const char* Category(int part) {
    static const char* cats[kNumParts] = {"head", "arm", "arm", "torso", "leg", "leg"};
    return cats[part];
}

bool Sided(int part) { return part == 1 || part == 2 || part == 4 || part == 5; }

std::vector<std::string> SplitWords(const std::string& s) {
    std::vector<std::string> out;
    size_t i = 0;
    while (i < s.size()) {
        while (i < s.size() && s[i] == ' ') ++i;
        size_t j = i;
        while (j < s.size() && s[j] != ' ') ++j;
        if (j > i) out.push_back(s.substr(i, j - i));
        i = j;
    }
    return out;
}

std::string JoinWords(const std::vector<std::string>& w, size_t b = 0, size_t e = std::string::npos) {
    std::string out;
    for (size_t i = b; i < std::min(e, w.size()); ++i) out += (out.empty() ? "" : " ") + w[i];
    return out;
}

std::string ReplaceAll(std::string s, const std::string& from, const std::string& to) {
    for (size_t p = 0; (p = s.find(from, p)) != std::string::npos; p += to.size())
        s.replace(p, from.size(), to);
    return s;
}

// Everyday verbs of a few broad classes, read as the inventory verb of their class ("peers" → look,
// "hunches" → bend). General, not per prompt; verbs that head a held-out phrasing of the inventory are never
// used (LoadSynonyms drops them), so the corpus's held-out split stays unseen.
const std::map<std::string, std::string>& SynonymTable() {
    static const std::map<std::string, std::string> table = {
        {"stare", "look"},     {"peer", "look"},     {"peek", "look"},      {"glare", "look"},
        {"watch", "look"},     {"wander", "walk"},   {"amble", "walk"},     {"saunter", "walk"},
        {"pace", "walk"},      {"trudge", "walk"},   {"hike", "walk"},      {"sprint", "walk"},
        {"trot", "walk"},      {"dash", "walk"},     {"bounce", "jump"},    {"bound", "jump"},
        {"vault", "jump"},     {"hunch", "bend"},    {"stoop", "bend"},     {"slump", "bend"},
        {"double", "bend"},    {"slouch", "bend"},   {"wobble", "balance"}, {"teeter", "balance"},
        {"totter", "balance"}, {"perch", "balance"}, {"waddle", "walk"},    {"shuffle", "walk"},
        {"limp", "walk"},      {"stagger", "walk"},  {"stumble", "walk"},   {"strut", "walk"},
        {"plod", "walk"},      {"tiptoe", "walk"},   {"sneak", "walk"},     {"creep", "walk"},
        {"glide", "walk"},     {"skate", "walk"},
    };
    return table;
}

// Verbs of touching a body part with the hand, read as the lexicon's "touch" (acts on parts: the hand moves,
// the part touched does not). General, like the table above.
const std::map<std::string, std::string>& ContactVerbs() {
    static const std::map<std::string, std::string> table = {
        {"cover", "touch"}, {"pat", "touch"},   {"stroke", "touch"}, {"massage", "rub"}, {"clutch", "touch"},
        {"cup", "touch"},   {"grasp", "touch"}, {"press", "touch"},  {"pet", "touch"},   {"shield", "touch"},
        {"slap", "touch"},  {"smack", "touch"}, {"poke", "touch"},
    };
    return table;
}

// Verbs of holding a thing, read as the lexicon's holding verbs (the noun phrase after them is the object,
// the arms that hold it the contact: "cradles a baby in her arms"). General, like the tables above.
const std::map<std::string, std::string>& HoldingVerbs() {
    static const std::map<std::string, std::string> table = {
        {"cradle", "hold"}, {"tote", "carry"}, {"toss", "throw"},  {"hurl", "throw"},
        {"fling", "throw"}, {"haul", "carry"}, {"embrace", "hug"}, {"cuddle", "hug"},
    };
    return table;
}

// Verbs of getting about and of jumping: by the corpus's convention they move the legs only, unless the
// clause names other parts ("runs along the beach", "marches on the spot"; "walks swinging his arms" names
// the arms).
const std::set<std::string>& LegsOnlyVerbs() {
    static const std::set<std::string> verbs = {
        "walk",  "run",    "jog",    "march", "sprint", "stroll",  "stride",  "hike",    "trot",
        "skip",  "hop",    "jump",   "leap",  "wander", "amble",   "saunter", "pace",    "trudge",
        "bound", "bounce", "spring", "dash",  "waddle", "shuffle", "limp",    "stagger", "stumble",
        "strut", "plod",   "tiptoe", "sneak", "creep",  "glide",   "skate"};
    return verbs;
}

// Nouns after "hold" / "keep" that are postures, not held things.
const std::set<std::string>& AbstractObjects() {
    static const std::set<std::string> words = {"balance", "pose", "position", "posture", "stance", "breath"};
    return words;
}

// Words that say a limb is held away from rest. A rest phrasing ("with the arms hanging down") never stands
// for a text that has one it lacks ("with the arms up"), however close MiniLM finds them; "look straight
// ahead" keeps its "ahead".
const std::set<std::string>& ActiveWords() {
    static const std::set<std::string> active = {
        "up",    "upward",       "upwards", "high",  "overhead", "above",  "raised",  "lifted",
        "out",   "outstretched", "wide",    "apart", "air",      "spread", "forward", "ahead",
        "front", "folded",       "crossed", "bent",  "tucked",   "behind", "fold",    "cross",
        "raise", "lift",         "bend",    "tuck",  "stretch",  "extend", "point",   "together"};
    return active;
}

// The active words of `text` that `rest_text` lacks.
bool ActiveBeyond(const std::string& text, const std::string& rest_text) {
    const auto rest = SplitWords(rest_text);
    for (const auto& w : SplitWords(text))
        if (ActiveWords().count(w) && std::find(rest.begin(), rest.end(), w) == rest.end()) return true;
    return false;
}

// Prepositions that open an adjunct ("at the sky", "to a neighbour", "in prayer"): a phrase of these with no
// body part in it says where or why, not what moves, and the clause is also matched without it.
const std::set<std::string>& AdjunctPrepositions() {
    static const std::set<std::string> preps = {
        "at",     "to",    "toward", "towards", "through", "into",    "in",   "for",  "from",
        "behind", "along", "around", "past",    "over",    "under",   "near", "like", "onto",
        "on",     "down",  "across", "beside",  "by",      "against", "off"};
    return preps;
}

// One embedded inventory phrasing.
struct Entry {
    std::string text;      // normalised, side words removed
    int primitive = -1;    // definition primitive, or
    int composition = -1;  // composition
    bool rest = false;
    bool both = false;         // a both-sides rest phrasing ("with the arms at the sides")
    bool other_first = false;  // the template's first side placeholder is {other} ("stand on the other leg")
    std::set<std::string> cats;  // the part categories it moves (Impl::Categories), filled once by Build
};

}  // namespace

struct MeaningParser::Impl {
    Lexicon lex;  // with the inventory's verbs
    RuleParser rules{Lexicon{}};
    ActionInventory inv;
    std::shared_ptr<const text::MiniLmEncoder> encoder;
    std::vector<Entry> entries;
    Eigen::MatrixXf emb;  // entries × 384, unit rows
    double embed_seconds = 0;
    std::map<std::string, std::string> synonyms;  // SynonymTable less the held-out phrasings' verbs

    // Lower-case words → the text matched: leading auxiliaries dropped, the first verb in its base form,
    // side words removed ("both" → "the"), "the the" collapsed.
    std::string Normalize(const std::vector<std::string>& words) const {
        std::vector<std::string> w;
        bool verb_done = false;
        for (size_t k = 0; k < words.size(); ++k) {
            const std::string& x = words[k];
            if (w.empty() && !verb_done && lex.auxiliaries.count(x)) continue;
            std::string y = x;
            if (!verb_done) {
                if (const auto* heads = lex.HeadsOf(y)) {
                    y = heads->front();
                    verb_done = true;
                    if (const auto it = synonyms.find(y); it != synonyms.end()) y = it->second;
                }
            }
            if (y == "left" || y == "right") continue;
            if (y == "both") y = "the";
            // "turns her face away": the face is the head ("face forward" is the verb).
            if (y == "face" && !w.empty() && w.back() == "the") y = "head";
            if (y == "the" && !w.empty() && w.back() == "the") continue;
            w.push_back(y);
        }
        return JoinWords(w);
    }

    bool IsPartWord(const std::string& w) const { return lex.part_words.count(w) > 0; }

    // A text that puts a limb on, behind or above another body part ("with the hands on top of the head",
    // "hands braced on his knees"): a pose, never a rest phrasing, which lacks that part.
    bool PlacesOnBody(const std::string& text, const Entry& rest_entry) const {
        static const std::set<std::string> place = {
            "on", "onto", "behind", "above", "over", "across", "against", "around", "to", "under", "between"};
        const auto w = SplitWords(text), rest = SplitWords(rest_entry.text);
        // The arms rest at the sides only: hands on anything else ("on the table", "against the wall")
        // are held there.
        const bool arm_rest = rest_entry.cats.size() == 1 && rest_entry.cats.count("arm");
        for (size_t i = 0; arm_rest && i + 1 < w.size(); ++i) {
            // Hands "in the lap / pockets" are held there too.
            if ((!place.count(w[i]) && w[i] != "in") || w[i] == "to") continue;
            size_t j = i + 1;
            while (j < w.size() && (lex.determiners.count(w[j]) || lex.sides.count(w[j]))) ++j;
            if (j < w.size() && w[j] != "side" && w[j] != "sides") return true;
        }
        for (size_t i = 1; i < w.size(); ++i) {
            if (!IsPartWord(w[i]) || std::find(rest.begin(), rest.end(), w[i]) != rest.end()) continue;
            for (size_t j = i; j-- > 0 && j + 4 >= i;) {
                if (place.count(w[j])) return true;
                if (!lex.determiners.count(w[j]) && !lex.sides.count(w[j]) && w[j] != "top" && w[j] != "of")
                    break;
            }
        }
        return false;
    }

    // What follows "with" says something of the parts ("with the arms up", "with both hands on the hips"),
    // not only which parts ("with her hands", "with his head"): a "with" phrase without it means nothing.
    bool HasPredicate(const std::vector<std::string>& w) const {
        for (const auto& x : w) {
            // A manner adverb says nothing of the parts ("rolls his head slowly").
            const bool adverb = x.size() > 4 && x.compare(x.size() - 2, 2, "ly") == 0;
            if (x != "with" && x != "and" && x != "the" && !IsPartWord(x) && !lex.determiners.count(x) &&
                !lex.sides.count(x) && !adverb)
                return true;
        }
        return false;
    }

    // A clause that opens with a word in no vocabulary, not a part, side or determiner: an unknown verb
    // ("ducks his head", "poses with her hands").
    bool OpensWithUnknownVerb(const std::vector<std::string>& w) const {
        return !w.empty() && w[0] != "with" && !lex.HeadsOf(w[0]) && !IsPartWord(w[0]) &&
               !lex.determiners.count(w[0]) && !lex.sides.count(w[0]) && !lex.auxiliaries.count(w[0]);
    }

    // The parts a "with" phrase places on something ("with two hands on the steering wheel"), when no
    // inventory action matched: they move, "put the left hand on the steering wheel".
    std::vector<std::pair<int, std::string>> PlacedParts(const std::vector<std::string>& w) const {
        static const std::set<std::string> place = {"on",     "onto",   "against", "behind", "over",
                                                    "across", "around", "above",   "under",  "in"};
        std::vector<std::pair<int, std::string>> out;
        if (w.size() < 4 || w[0] != "with") return out;
        size_t i = 1;
        std::string side;
        const PartWord* pw = nullptr;
        while (i < w.size() && (lex.determiners.count(w[i]) || lex.sides.count(w[i]) || w[i] == "the")) {
            if (lex.sides.count(w[i])) side = lex.sides.at(w[i]);
            ++i;
        }
        if (i + 2 >= w.size() || !IsPartWord(w[i]) || !place.count(w[i + 1])) return out;
        pw = &lex.part_words.at(w[i]);
        if (pw->part != "arm" && pw->part != "leg") return out;
        const std::string rest = JoinWords(w, i + 1);
        const auto sides = side == "both" || (side.empty() && pw->plural)
                               ? std::vector<std::string>{"left", "right"}
                               : std::vector<std::string>{side.empty() ? lex.default_side : side};
        for (const auto& sd : sides) {
            const int part = PartIndex(sd + "_" + pw->part);
            if (part >= 0) out.push_back({part, "put the " + sd + " " + pw->singular + " " + rest});
        }
        return out;
    }

    // The parts an unknown verb takes as its object ("ducks his head", "pumps her fist", "shows off both
    // biceps", "hooks his thumbs in his belt"): when no inventory action matched, the verb moves them.
    // Texts "VERB the left arm"; none when a "with" comes first ("poses with her hands" says nothing).
    std::vector<std::pair<int, std::string>> ObjectParts(const std::vector<std::string>& w) const {
        std::vector<std::pair<int, std::string>> out;
        if (w.size() < 2 || !OpensWithUnknownVerb(w)) return out;
        static const std::set<std::string> particles = {"up", "out", "down", "back", "off", "in"};
        size_t i = 1;
        if (particles.count(w[i])) ++i;
        if (i >= w.size() || w[i] == "with") return out;
        // The verb in base form where its -s is plain ("ducks" → "duck"); otherwise "move".
        std::string verb = "move";
        const std::string& x = w[0];
        if (x.size() > 3 && x.back() == 's' && x[x.size() - 2] != 's' && x[x.size() - 2] != 'e' &&
            x[x.size() - 2] != 'u')
            verb = x.substr(0, x.size() - 1);
        std::string side;
        // "shades his eyes with his left hand", "taps his chin with a finger": the limb it is done with
        // moves, not the part it is done to.
        for (size_t j = i; j + 1 < w.size(); ++j) {
            if (w[j] != "with") continue;
            size_t q = j + 1;
            while (q < w.size() && (lex.determiners.count(w[q]) || lex.sides.count(w[q]) || w[q] == "the")) {
                if (lex.sides.count(w[q])) side = lex.sides.at(w[q]);
                ++q;
            }
            const auto it = q < w.size() ? lex.part_words.find(w[q]) : lex.part_words.end();
            if (it == lex.part_words.end() || (it->second.part != "arm" && it->second.part != "leg")) {
                side.clear();
                break;
            }
            i = q;
            break;
        }
        for (; i < w.size(); ++i) {
            if (lex.sides.count(w[i])) side = lex.sides.at(w[i]);
            const auto it = lex.part_words.find(w[i]);
            if (it == lex.part_words.end()) {
                // The object is the parts right after the verb; the words after them say where.
                if (lex.sides.count(w[i]) || lex.determiners.count(w[i]) || w[i] == "and" || w[i] == "the")
                    continue;
                break;
            }
            const PartWord& pw = it->second;
            const std::string cat = side.empty() && !pw.unsided_part.empty() ? pw.unsided_part : pw.part;
            std::vector<std::string> sides = {""};
            if (cat == "arm" || cat == "leg")
                sides = side == "both" || (side.empty() && pw.plural)
                            ? std::vector<std::string>{"left", "right"}
                            : std::vector<std::string>{side.empty() ? lex.default_side : side};
            for (const auto& sd : sides) {
                const int part = PartIndex(sd.empty() ? cat : sd + "_" + cat);
                if (part >= 0)
                    out.push_back({part, verb + " the " + (sd.empty() ? "" : sd + " ") + pw.singular});
            }
            side.clear();
        }
        return out;
    }

    // A clause the rules read as a bare part list reusing the previous verb, that opens with a word in verb
    // form the lexicon lacks and its object ("…, and pushes both hands out"): its own verb, not the reused
    // one.
    bool UnknownVerbForm(const std::vector<std::string>& w) const {
        if (w.size() < 2 || lex.HeadsOf(w[0]) || IsPartWord(w[0]) || lex.determiners.count(w[0]) ||
            lex.sides.count(w[0]))
            return false;
        const std::string& x = w[0];
        auto ends = [&](const std::string& suf) {
            return x.size() > suf.size() + 1 && x.compare(x.size() - suf.size(), suf.size(), suf) == 0;
        };
        return (ends("s") || ends("ed") || ends("ing")) &&
               (lex.determiners.count(w[1]) || w[1] == "the" || w[1] == "both" || IsPartWord(w[1]));
    }

    // The limb category ("arm", "leg") of the part word right after the first side word, else "".
    std::string SideCategory(const std::vector<std::string>& w) const {
        for (size_t i = 0; i + 1 < w.size(); ++i) {
            if (w[i] != "left" && w[i] != "right") continue;
            const auto it = lex.part_words.find(w[i + 1]);
            return it == lex.part_words.end() ? "" : it->second.part;
        }
        return "";
    }

    // A primitive with an "on {poss} {other} …" phrasing: its side is the one not stood on.
    bool StandsOnOther(const motion::Primitive& def) const {
        for (const auto& t : def.phrasing_templates)
            if (t.find("on {poss} {other}") != std::string::npos) return true;
        return false;
    }

    // A clause that opens with a body part and goes on about it ("the arms hanging loosely", "hands on
    // hips"), as opposed to a bare part list that reuses the previous verb ("… and the right leg").
    bool IsAbsolute(const std::vector<std::string>& w) const {
        size_t i = 0;
        while (i < w.size() && (lex.determiners.count(w[i]) || lex.sides.count(w[i]))) ++i;
        if (i >= w.size() || !IsPartWord(w[i])) return false;
        for (size_t j = i + 1; j < w.size(); ++j) {
            if (!IsPartWord(w[j]) && !lex.sides.count(w[j]) && !lex.determiners.count(w[j]) && w[j] != "and")
                return true;
        }
        return false;
    }

    // The texts a clause span is matched as: the whole, and the whole without each adjunct phrase that names
    // no body part (and without all of them). The best-scoring one stands for the span.
    std::vector<std::string> Variants(const std::vector<std::string>& w) const {
        std::vector<std::string> out = {Normalize(w)};
        std::vector<std::pair<size_t, size_t>> pps;
        for (size_t i = 1; i < w.size(); ++i) {
            if (!AdjunctPrepositions().count(w[i]) || w[i] == "with") continue;
            // "down" / "over" right after the verb are particles ("look down", "lean over"), not adjuncts.
            if ((w[i] == "down" || w[i] == "over" || w[i] == "off") &&
                (i + 1 >= w.size() ||
                 (!lex.determiners.count(w[i + 1]) && !lex.sides.count(w[i + 1]) && !IsPartWord(w[i + 1]))))
                continue;
            size_t j = i + 1;
            bool part = false;
            while (j < w.size() && w[j] != "with" && !(AdjunctPrepositions().count(w[j]) && j > i + 1)) {
                part = part || IsPartWord(w[j]) || (j + 1 < w.size() && IsPartWord(w[j] + " " + w[j + 1]));
                ++j;
            }
            // A body part after a preposition of direction is where one looks or aims ("over his left
            // shoulder", "at his feet"); after one of contact ("on the hips", "across the chest") it is
            // the pose itself, and that phrase stays.
            // "From the hips / waist" is where a bend starts, not a part that moves.
            static const std::set<std::string> direction = {"over",    "behind", "past", "toward",
                                                            "towards", "at",     "from"};
            // Inside a "with" phrase about a part it is where that part is ("with her arms over her head").
            bool in_with = false;
            for (size_t k = 0; k < i; ++k)
                if (w[k] == "with")
                    for (size_t q = k + 1; q < i; ++q) in_with = in_with || IsPartWord(w[q]);
            // "at / by the sides" is where a resting arm is, not an adjunct.
            bool sides = false;
            for (size_t q = i; q < j; ++q) sides = sides || w[q] == "side" || w[q] == "sides";
            if (sides && (w[i] == "at" || w[i] == "by" || w[i] == "to")) {
                i = j - 1;
                continue;
            }
            if ((!part || (direction.count(w[i]) && !in_with)) && j > i + 1) pps.push_back({i, j});
            i = j - 1;
        }
        auto without = [&](const std::vector<std::pair<size_t, size_t>>& drop) {
            std::vector<std::string> v;
            for (size_t i = 0; i < w.size(); ++i) {
                bool in = false;
                for (const auto& [b, e] : drop) in = in || (i >= b && i < e);
                if (!in) v.push_back(w[i]);
            }
            return Normalize(v);
        };
        for (const auto& pp : pps) out.push_back(without({pp}));
        if (pps.size() > 1) out.push_back(without(pps));
        std::sort(out.begin() + 1, out.end());
        out.erase(std::unique(out.begin() + 1, out.end()), out.end());
        // A shortened "with" phrase that no longer says anything of its parts ("with the hands" from "with
        // the hands on the table") is no reading of it.
        auto bare_with = [&](const std::string& t) {
            const auto v = SplitWords(t);
            // Nor does "keep the hands" from "keep the hands in the pockets".
            if (!v.empty() && (v[0] == "keep" || v[0] == "hold") && !HasPredicate({v.begin() + 1, v.end()}))
                return true;
            const auto at = std::find(v.begin(), v.end(), "with");
            return at != v.end() && at + 1 != v.end() && !HasPredicate({at, v.end()});
        };
        out.erase(
            std::remove_if(out.begin() + 1, out.end(),
                           [&](const std::string& t) { return t.empty() || t == out[0] || bare_with(t); }),
            out.end());
        return out;
    }

    std::string TemplateText(const std::string& templ) const {
        std::string s = ReplaceAll(templ, "{side}", "");
        s = ReplaceAll(s, "{other}", "");
        s = ReplaceAll(s, "{poss}", "the");
        return Normalize(SplitWords(s));
    }

    void AddEntries(const std::vector<std::string>& templates, Entry base) {
        for (const auto& t : templates) {
            Entry e = base;
            e.text = TemplateText(t);
            const size_t ps = t.find("{side}"), po = t.find("{other}");
            e.other_first = po != std::string::npos && (ps == std::string::npos || po < ps);
            if (!e.text.empty()) entries.push_back(std::move(e));
        }
    }

    void Build() {
        for (size_t i = 0; i < inv.primitives.size(); ++i) {
            const auto& p = inv.primitives[i];
            if (p.mirrored) continue;
            Entry e;
            e.primitive = static_cast<int>(i);
            e.rest = p.rest;
            AddEntries(p.phrasing_templates, e);  // never the held-out phrasings: they are the test
            AddEntries(p.with_templates, e);
            e.both = true;
            AddEntries(p.both_with_templates, e);
        }
        for (size_t i = 0; i < inv.compositions.size(); ++i) {
            const auto& c = inv.compositions[i];
            if (c.mirrored) continue;
            Entry e;
            e.composition = static_cast<int>(i);
            AddEntries(c.phrasing_templates, e);
        }
        for (auto& e : entries) e.cats = ComputeCategories(e);
        // One entry per distinct (text, meaning).
        std::vector<std::string> texts;
        for (const auto& e : entries) texts.push_back(e.text);
        const auto t0 = std::chrono::steady_clock::now();
        emb = encoder->EncodeBatch(texts);
        embed_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    }

    // The parts an entry moves (primitive: its part; composition: its non-rest parts), ignoring sides.
    const std::set<std::string>& Categories(const Entry& e) const { return e.cats; }
    std::set<std::string> ComputeCategories(const Entry& e) const {
        std::set<std::string> out;
        if (e.primitive >= 0) out.insert(Category(inv.primitives[e.primitive].part));
        if (e.composition >= 0) {
            const auto& c = inv.compositions[e.composition];
            for (int p = 0; p < kNumParts; ++p) {
                if (c.parts[p] != inv.rest[p]) out.insert(Category(p));
            }
        }
        return out;
    }

    // Best entry for an embedding; `movers` (part categories the clause names) break near ties. `skip` is an
    // entry left out (calibration).
    std::pair<int, double> Best(const Eigen::VectorXf& q, const std::vector<std::string>& movers,
                                double margin, int skip = -1, const std::string* query = nullptr,
                                bool only_named = false) const {
        const Eigen::VectorXf s = emb * q;
        return BestOf(s, movers, margin, skip, query, only_named);
    }

    // An arm "at / by / to the side(s)" with no active word ("with his arms up at his sides" has one).
    bool AtTheSides(const std::string& text) const {
        const auto w = SplitWords(text);
        bool arm = false, at = false;
        for (size_t i = 0; i < w.size(); ++i) {
            if (const auto it = lex.part_words.find(w[i]);
                it != lex.part_words.end() && it->second.part == "arm")
                arm = true;
            if ((w[i] == "side" || w[i] == "sides") && i >= 2 && w[i - 1] == "the" &&
                (w[i - 2] == "at" || w[i - 2] == "by" || w[i - 2] == "to"))
                at = true;
            if (ActiveWords().count(w[i])) return false;
        }
        return arm && at;
    }

    // A text saying up of an entry saying down, or the reverse.
    static bool OppositeDirection(const std::string& text, const std::string& entry_text) {
        static const std::set<std::string> up = {"up",    "upward",  "upwards", "overhead",
                                                 "above", "ceiling", "sky",     "stars"};
        static const std::set<std::string> down = {"down", "downward", "downwards", "floor"};
        bool tu = false, td = false, eu = false, ed = false;
        for (const auto& x : SplitWords(text)) tu = tu || up.count(x), td = td || down.count(x);
        for (const auto& x : SplitWords(entry_text)) eu = eu || up.count(x), ed = ed || down.count(x);
        if ((tu && !td && ed && !eu) || (td && !tu && eu && !ed)) return true;
        // Forward and back ("tilts forward" is no "tilt the head back"); "the back" is the body part.
        auto fb = [](const std::string& t, bool* f, bool* b) {
            const auto w = SplitWords(t);
            for (size_t i = 0; i < w.size(); ++i) {
                *f = *f || w[i] == "forward" || w[i] == "forwards";
                *b = *b || ((w[i] == "back" && (i == 0 || w[i - 1] != "the")) || w[i] == "backward" ||
                            w[i] == "backwards");
            }
        };
        bool tf = false, tb = false, ef = false, eb = false;
        fb(text, &tf, &tb);
        fb(entry_text, &ef, &eb);
        return (tf && !tb && eb && !ef) || (tb && !tf && ef && !eb);
    }

    // A head rest ("with the head level") never stands for a head held down, back or turned.
    bool HeadHeldAway(const std::string& text, const Entry& rest_entry) const {
        static const std::set<std::string> away = {
            "down",    "bowed",   "lowered", "tilted", "turned", "back", "cocked", "hanging", "hung",
            "dropped", "drooped", "bent",    "up",     "raised", "on",   "onto",   "against"};
        if (!(rest_entry.cats.size() == 1 && rest_entry.cats.count("head"))) return false;
        for (const auto& x : SplitWords(text))
            if (away.count(x)) return true;
        return false;
    }
    // The same from the entries' similarities `s` (one column of emb · Qᵀ for a batch).
    template <class Scores>
    std::pair<int, double> BestOf(const Scores& s, const std::vector<std::string>& movers, double margin,
                                  int skip = -1, const std::string* query = nullptr, bool only_named = false,
                                  const std::set<std::string>* places = nullptr,
                                  const std::string* whole = nullptr) const {
        int best = -1, agree = -1;
        auto not_rest = [&](const std::string& t, const Entry& e) {
            return ActiveBeyond(t, e.text) || PlacesOnBody(t, e) || HeadHeldAway(t, e);
        };
        for (int i = 0; i < static_cast<int>(entries.size()); ++i) {
            if (i == skip) continue;
            // Nor for a shortened reading of a text that is none ("rest the head" from "rests her head on
            // the desk").
            if (query && entries[i].rest &&
                (not_rest(*query, entries[i]) || (whole && not_rest(*whole, entries[i]))))
                continue;
            // Arms "at / by the sides" are at rest whatever the verb ("holds his arms at his sides").
            if (query && !entries[i].rest && Categories(entries[i]).count("arm") && AtTheSides(*query))
                continue;
            // Both legs named ("with his legs apart") is no stance on one of them.
            if (query && entries[i].primitive >= 0 && StandsOnOther(inv.primitives[entries[i].primitive])) {
                bool plural = false;
                // Or on both feet's toes or heels ("stands on her toes").
                for (const auto& x : SplitWords(*query)) {
                    const auto pw = lex.part_words.find(x);
                    plural = plural ||
                             (pw != lex.part_words.end() && pw->second.part == "leg" && pw->second.plural);
                }
                if (plural) continue;
            }
            // Never the opposite direction ("reaches up" is no "reach down", "looking upward" no "look
            // down").
            if (query && OppositeDirection(*query, entries[i].text)) continue;
            // A rest phrasing that names a part never stands for a text naming none ("with a cane" is no
            // "with the leg straight").
            if (query && entries[i].rest) {
                bool entry_part = false, query_part = false;
                for (const auto& x : SplitWords(entries[i].text)) entry_part = entry_part || IsPartWord(x);
                for (const auto& x : SplitWords(*query)) query_part = query_part || IsPartWord(x);
                if (entry_part && !query_part) continue;
            }
            // A rest stands for the parts the text names ("hands pressed together" is no "feet together").
            if (entries[i].rest && (!movers.empty() || (places && !places->empty()))) {
                bool named = false;
                for (const auto& c : Categories(entries[i]))
                    named = named || std::find(movers.begin(), movers.end(), c) != movers.end() ||
                            (places && places->count(c));
                if (!named) continue;
            }
            // Parts named only as a place ("with his hands on his knees") are not what moves.
            if (places && !places->empty() && !movers.empty() && !Categories(entries[i]).empty()) {
                bool only_places = true;
                for (const auto& c : Categories(entries[i]))
                    only_places = only_places && places->count(c) &&
                                  std::find(movers.begin(), movers.end(), c) == movers.end();
                if (only_places) continue;
            }
            if (only_named && !movers.empty()) {
                // An unknown verb says nothing of its own: only the parts the clause names can move.
                bool inside = true;
                for (const auto& c : Categories(entries[i]))
                    inside = inside && std::find(movers.begin(), movers.end(), c) != movers.end();
                if (!inside) continue;
            }
            if (best < 0 || s[i] > s[best]) best = i;
            if (movers.empty()) continue;
            const auto& cats = Categories(entries[i]);
            bool ok = false;
            for (const auto& m : movers) ok = ok || cats.count(m);
            if (ok && (agree < 0 || s[i] > s[agree])) agree = i;
        }
        // An entry that moves none of the parts the clause moves is another action, however close ("sways
        // her hips" is no "put the hands on the hips"): the best that agrees, or (below the threshold) the
        // rules.
        bool disjoint = best >= 0 && !movers.empty();
        for (const auto& mv : movers) disjoint = disjoint && !Categories(entries[best]).count(mv);
        if (agree >= 0 && (s[agree] >= s[best] - margin || disjoint)) best = agree;
        return {best, best < 0 ? -1.0 : static_cast<double>(s[best])};
    }
};

namespace {

std::mutex cache_mutex;
std::map<std::string, std::weak_ptr<const MeaningParser::Impl>> cache;

// SynonymTable without the verbs the inventory already has or that head a held-out phrasing.
std::map<std::string, std::string> LoadSynonyms(const ActionInventory& inv) {
    std::set<std::string> heldout;
    for (const auto& p : inv.primitives)
        for (const auto& t : p.heldout_templates) heldout.insert(t.substr(0, t.find(' ')));
    for (const auto& c : inv.compositions)
        for (const auto& t : c.heldout_templates) heldout.insert(t.substr(0, t.find(' ')));
    std::map<std::string, std::string> out;
    for (const auto& [word, verb] : SynonymTable()) {
        if (!heldout.count(word) && !inv.verbs.count(word)) out[word] = verb;
    }
    return out;
}

Lexicon WithInventoryVerbs(Lexicon lex, const ActionInventory& inv,
                           const std::map<std::string, std::string>& synonyms) {
    for (const auto& [word, verb] : synonyms) {
        if (lex.verbs.count(word)) continue;
        VerbEntry e;
        e.key = word;
        e.words = {word};
        for (const auto& f : RegularForms(word)) {
            if (lex.sides.count(f) || lex.part_words.count(f) || lex.determiners.count(f)) continue;
            auto& heads = lex.forms_to_heads[f];
            if (std::find(heads.begin(), heads.end(), word) == heads.end()) heads.push_back(word);
        }
        lex.verbs[word] = std::move(e);
    }
    for (const auto* table : {&ContactVerbs(), &HoldingVerbs()}) {
        for (const auto& [word, like] : *table) {
            const auto it = lex.verbs.find(like);
            if (lex.verbs.count(word) || it == lex.verbs.end()) continue;
            VerbEntry e = it->second;
            e.key = word;
            e.words = {word};
            for (auto& [part, text] : e.parts) text = ReplaceAll(text, like + " ", word + " ");
            for (const auto& f : RegularForms(word)) {
                if (lex.sides.count(f) || lex.part_words.count(f) || lex.determiners.count(f)) continue;
                auto& heads = lex.forms_to_heads[f];
                if (std::find(heads.begin(), heads.end(), word) == heads.end()) heads.push_back(word);
            }
            lex.verbs[word] = std::move(e);
        }
    }
    for (const auto& [base, forms] : inv.verbs) {
        if (lex.verbs.count(base)) continue;
        VerbEntry e;
        e.key = base;
        e.words = {base};
        std::vector<std::string> all = {base, forms[0], forms[1], forms[2]};
        for (const auto& f : all) {
            // "left" (leave), "face", "set": words that mean something else to the rules stay theirs.
            if (lex.sides.count(f) || lex.part_words.count(f) || lex.determiners.count(f)) continue;
            auto& heads = lex.forms_to_heads[f];
            if (std::find(heads.begin(), heads.end(), base) == heads.end()) heads.push_back(base);
        }
        lex.verbs[base] = std::move(e);
    }
    return lex;
}

struct Slot {
    int priority = 0;
    std::vector<std::string> texts;
};

void Add(std::array<Slot, kNumParts>* slots, int part, int priority, const std::string& text) {
    Slot& s = (*slots)[part];
    if (priority < s.priority) return;
    if (priority > s.priority) {
        s.priority = priority;
        s.texts.clear();
    }
    if (std::find(s.texts.begin(), s.texts.end(), text) == s.texts.end()) s.texts.push_back(text);
}

// The side words of a clause in order, and whether it speaks of both sides.
struct SideInfo {
    std::vector<Side> sides;
    bool both = false;
    bool on_side = false;  // the first side word follows "on" / "onto" ("stands on the left foot")
    // The first side word right before a body part ("with his right arm"), which says the limb where a
    // direction comes first ("points to the left with his right arm"); kNone when there is none.
    Side limb = Side::kNone;
    bool limb_on = false;  // that side word follows "on" / "onto"
};

Side PartSide(int part) { return part == 1 || part == 4 ? Side::kLeft : Side::kRight; }

SideInfo Sides(const RuleClause& c, const Lexicon& lex) {
    SideInfo s;
    for (size_t i = 0; i < c.words.size(); ++i) {
        const std::string& w = c.words[i];
        // "on the left foot", "on only the right foot", "on just her left leg".
        const bool on = (w == "left" || w == "right") && [&] {
            size_t j = i;
            while (j > 0 && (c.words[j - 1] == "the" || c.words[j - 1] == "only" || c.words[j - 1] == "just"))
                --j;
            return j > 0 && (c.words[j - 1] == "on" || c.words[j - 1] == "onto");
        }();
        if ((w == "left" || w == "right") && s.sides.empty()) s.on_side = on;
        if ((w == "left" || w == "right") && s.limb == Side::kNone && i + 1 < c.words.size() &&
            lex.part_words.count(c.words[i + 1])) {
            s.limb = w == "left" ? Side::kLeft : Side::kRight;
            s.limb_on = on;
        }
        if (w == "left") s.sides.push_back(Side::kLeft);
        if (w == "right") s.sides.push_back(Side::kRight);
        if (w == "both") s.both = true;
    }
    s.both = s.both || (c.plural && s.sides.empty());
    return s;
}

Side Opposite(Side s) { return s == Side::kLeft ? Side::kRight : Side::kLeft; }

}  // namespace

MeaningParser::MeaningParser(Lexicon lexicon, const MeaningOptions& options) : options_(options) {
    const std::string actions = motion::ResolveActionInventoryPath(options.actions_path);
    const std::string minilm = text::ResolveMiniLmDir(options.minilm_dir);
    const std::string key = actions + "\n" + lexicon.source + "\n" + minilm;
    // The head is per parser (the options choose it); the inventory, encoder and embeddings are shared.
    if (options.head_path != "none")
        head_ = std::make_shared<const PartMotionHead>(
            PartMotionHead::Load(ResolvePartMotionPath(options.head_path)));
    std::lock_guard<std::mutex> lock(cache_mutex);
    if (auto hit = cache[key].lock()) {
        impl_ = hit;
        return;
    }
    auto impl = std::make_shared<Impl>();
    impl->inv = motion::LoadActionInventory(actions);
    impl->synonyms = LoadSynonyms(impl->inv);
    impl->lex = WithInventoryVerbs(std::move(lexicon), impl->inv, impl->synonyms);
    impl->rules = RuleParser(impl->lex);
    impl->encoder = std::make_shared<const text::MiniLmEncoder>(text::MiniLmEncoder::Load(minilm));
    impl->Build();
    cache[key] = impl;
    impl_ = std::move(impl);
}

void MeaningParser::ApplyHead(const std::vector<RuleClause>& clauses, ParsedPrompt* parsed) const {
    const Impl& m = *impl_;
    std::array<float, kNumParts> bits{};
    for (int p = 0; p < kNumParts; ++p) bits[p] = parsed->part_texts[p] != kDoNothing ? 1.0f : 0.0f;
    const std::array<float, kNumParts> logits = head_->Logits(m.encoder->EncodeTokens(parsed->prompt), bits);
    std::vector<int> start;
    for (int p = 0; p < kNumParts; ++p) {
        const bool moves = parsed->part_texts[p] != kDoNothing;
        if (moves && logits[p] <= 0) parsed->part_texts[p] = kDoNothing;
        if (!moves && logits[p] > 0) start.push_back(p);
    }
    if (start.empty()) return;
    // A part the head moves and the match did not: the inventory primitive of that part (its own side) that
    // is closest to any clause of the prompt, or to the whole motion text.
    std::vector<std::string> texts;
    for (const RuleClause& c : clauses) texts.push_back(m.Normalize(c.words));
    texts.push_back(m.Normalize(SplitWords(parsed->text)));
    const Eigen::MatrixXf q = m.encoder->EncodeBatch(texts);
    const Eigen::MatrixXf s = m.emb * q.transpose();  // entries × texts
    for (const int p : start) {
        int best_prim = -1;
        float best = -2;
        for (int e = 0; e < static_cast<int>(m.entries.size()); ++e) {
            const Entry& en = m.entries[e];
            if (en.primitive < 0 || en.rest) continue;
            int prim = en.primitive;
            if (m.inv.primitives[prim].part != p) prim = m.inv.primitives[prim].mirror;
            if (prim < 0 || m.inv.primitives[prim].part != p || m.inv.primitives[prim].rest) continue;
            const float score = s.row(e).maxCoeff();
            if (score > best) {
                best = score;
                best_prim = prim;
            }
        }
        if (best_prim >= 0) parsed->part_texts[p] = m.inv.primitives[best_prim].phrasings.front();
    }
}

MeaningParser::~MeaningParser() = default;
MeaningParser::MeaningParser(MeaningParser&&) noexcept = default;

size_t MeaningParser::NumPhrasings() const { return impl_->entries.size(); }
double MeaningParser::EmbedSeconds() const { return impl_->embed_seconds; }

MeaningMatch MeaningParser::Match(const std::string& phrase) const {
    const Impl& m = *impl_;
    const auto [best, score] = m.Best(m.encoder->Encode(m.Normalize(SplitWords(phrase))), {}, 0);
    MeaningMatch out;
    if (best < 0) return out;
    const Entry& e = m.entries[best];
    out.score = score;
    out.entry = e.primitive >= 0 ? m.inv.primitives[e.primitive].id : m.inv.compositions[e.composition].id;
    out.phrasing = e.text;
    out.rest = e.rest;
    return out;
}

std::string MeaningParser::CheckPartTexts(const ParsedPrompt& parsed) const {
    const Impl& m = *impl_;
    // Lower-case words without punctuation, possessives → "the".
    auto words_of = [&](const std::string& text) {
        std::vector<std::string> w;
        for (auto x : SplitWords(text)) {
            std::string y;
            for (char ch : x) {
                const auto u = static_cast<unsigned char>(ch);
                if (std::isalnum(u) || ch == '-' || ch == '\'') y += static_cast<char>(std::tolower(u));
            }
            if (!y.empty()) w.push_back(m.lex.possessives.count(y) ? "the" : y);
        }
        return w;
    };
    const std::string prompt_norm = parsed.prompt.empty() ? "" : m.Normalize(words_of(parsed.prompt));
    const bool prompt_compound = !parsed.prompt.empty() && m.rules.Analyze(parsed.prompt).clauses.size() > 1;
    const std::string text_norm = parsed.text.empty() ? "" : m.Normalize(words_of(parsed.text));
    std::vector<std::string> texts;
    std::vector<std::vector<std::string>> raw;
    std::vector<int> parts;
    for (int p = 0; p < kNumParts; ++p) {
        if (parsed.part_texts[p] == kDoNothing) continue;
        raw.push_back(words_of(parsed.part_texts[p]));
        texts.push_back(m.Normalize(raw.back()));
        parts.push_back(p);
    }
    if (texts.empty()) return "";
    auto reject = [&](size_t i, const std::string& why) {
        return std::string(kPartNames[parts[i]]) + " '" + parsed.part_texts[parts[i]] +
               "' matches no action of the inventory for the " + kPartNames[parts[i]] + " (" + why + ")";
    };
    for (size_t i = 0; i < texts.size(); ++i) {
        const auto& w = raw[i];
        // A part text is an instruction: a verb the inventory, its verb classes or the lexicon know, first
        // (after an auxiliary or "to"). "the quarterly tax report", "left arm", "" are not.
        size_t v = 0;
        while (v < w.size() && (m.lex.auxiliaries.count(w[v]) || w[v] == "to")) ++v;
        if (v >= w.size() || !m.lex.HeadsOf(w[v])) return reject(i, "no verb");
        // The whole prompt (or the whole generalised text) handed to a part, when it says more than one
        // thing.
        if ((!prompt_norm.empty() && texts[i] == prompt_norm && prompt_compound) ||
            (!text_norm.empty() && texts[i] == text_norm && SplitWords(parsed.text).size() > 2 &&
             texts[i].rfind("a person", 0) == 0))
            return reject(i, "it echoes the whole prompt");
    }
    const Eigen::MatrixXf q = m.encoder->EncodeBatch(texts);
    for (size_t i = 0; i < texts.size(); ++i) {
        const int part = parts[i];
        const std::string cat = Category(part);
        // The part words it names: its own category, another's, and for a sided part the side words.
        bool own = false, other = false;
        for (size_t k = 0; k < raw[i].size(); ++k) {
            auto it = m.lex.part_words.find(raw[i][k]);
            if (k + 1 < raw[i].size() && m.lex.part_words.count(raw[i][k] + " " + raw[i][k + 1]))
                it = m.lex.part_words.find(raw[i][k] + " " + raw[i][k + 1]);
            if (it == m.lex.part_words.end()) continue;
            const bool unsided =
                it->second.unsided_part.size() && (k == 0 || !m.lex.sides.count(raw[i][k - 1]));
            const std::string c = unsided ? it->second.unsided_part : it->second.part;
            (c == cat ? own : other) = true;
        }
        const Eigen::VectorXf s = m.emb * q.row(static_cast<Eigen::Index>(i)).transpose();
        int best = -1, best_part = -1;
        for (int e = 0; e < static_cast<int>(m.entries.size()); ++e) {
            if (best < 0 || s[e] > s[best]) best = e;
            if (m.Categories(m.entries[e]).count(cat) && (best_part < 0 || s[e] > s[best_part]))
                best_part = e;
        }
        char buf[96];
        std::snprintf(buf, sizeof buf, "best %.2f", best < 0 ? -1.0 : static_cast<double>(s[best]));
        if (best < 0 || s[best] < options_.threshold)
            return reject(i, std::string(buf) + ", '" + (best < 0 ? "" : m.entries[best].text) + "'");
        // The best match for this part must be a real match and not far behind the best of all: a head
        // text that means "raise the arm" is another part's action. Naming only another part's words, it
        // must be this part's best outright.
        const double margin = other && !own ? 0.0 : options_.part_margin;
        if (best_part < 0 || s[best_part] < options_.threshold || s[best_part] < s[best] - margin) {
            std::snprintf(buf, sizeof buf, "it means another part's action: '%s' %.2f",
                          m.entries[best].text.c_str(), static_cast<double>(s[best]));
            return reject(i, buf);
        }
        // A sided part's text naming only the other side ("raise the right arm" as the left arm's), unless
        // the action is phrased by the other side ("stand on the right leg" lifts the left).
        if (Sided(part)) {
            const std::string mine = PartSide(part) == Side::kLeft ? "left" : "right";
            const std::string theirs = mine == "left" ? "right" : "left";
            const bool says_mine = std::find(raw[i].begin(), raw[i].end(), mine) != raw[i].end();
            const bool says_theirs = std::find(raw[i].begin(), raw[i].end(), theirs) != raw[i].end();
            if (says_theirs && !says_mine && !m.entries[best_part].other_first)
                return reject(i, "it names the " + theirs + " side");
        }
    }
    return "";
}

ParsedPrompt MeaningParser::Parse(std::string_view prompt) const {
    return ParseBatch({std::string(prompt)}).front();
}

std::vector<ParsedPrompt> MeaningParser::ParseBatch(const std::vector<std::string>& prompts) const {
    const Impl& m = *impl_;
    struct Piece {
        size_t prompt, clause;
        size_t begin, end;     // word span of the clause's words (with a reused verb prefixed)
        int group;             // 0 the whole clause, 1 its head before "with", 2 the "with …" tail
        size_t text0, ntexts;  // its variants' rows in `texts` (the best one stands for the piece)
    };
    std::vector<RuleAnalysis> analyses;
    std::vector<std::vector<std::vector<std::string>>> words;  // per prompt, per clause
    std::vector<Piece> pieces;
    std::vector<std::string> texts;
    auto add_piece = [&](size_t i, size_t k, size_t b, size_t e, int group, std::vector<std::string> v) {
        pieces.push_back({i, k, b, e, group, texts.size(), v.size()});
        texts.insert(texts.end(), v.begin(), v.end());
    };
    for (size_t i = 0; i < prompts.size(); ++i) {
        analyses.push_back(m.rules.Analyze(prompts[i]));
        words.emplace_back();
        std::string last_side;  // the side word an earlier clause named, for "the other foot"
        std::string one_part;   // the limb an earlier clause named by "one" ("one hand …, the other …")
        for (size_t k = 0; k < analyses[i].clauses.size(); ++k) {
            const RuleClause& c = analyses[i].clauses[k];
            std::vector<std::string> w = c.words;
            // "rest your weight on your left leg and pick the other foot up": "other" is the side an earlier
            // clause did not name; after "one hand …" (the default side) it is the other hand, named or not
            // ("one hand on her hip, the other waving", "raises one arm and then the other").
            std::string side_here, one_here;
            for (size_t j = 0; j < w.size(); ++j) {
                if (w[j] == "left" || w[j] == "right") {
                    if (side_here.empty()) side_here = w[j];
                } else if (w[j] == "one" && j + 1 < w.size() && m.IsPartWord(w[j + 1]) &&
                           (m.lex.part_words.at(w[j + 1]).part == "arm" ||
                            m.lex.part_words.at(w[j + 1]).part == "leg")) {
                    if (one_here.empty()) one_here = m.lex.part_words.at(w[j + 1]).singular;
                } else if (w[j] == "other" && j > 0 && w[j - 1] == "the" && !one_part.empty() &&
                           last_side.empty() && (j + 1 == w.size() || !m.IsPartWord(w[j + 1]))) {
                    w[j] = m.lex.default_side == "left" ? "right" : "left";
                    w.insert(w.begin() + j + 1, one_part);
                } else if (w[j] == "other" && (!last_side.empty() || !one_part.empty()) && j > 0 &&
                           w[j - 1] == "the" &&
                           (j + 1 == w.size() || m.IsPartWord(w[j + 1]) || w[j + 1] == "one")) {
                    const std::string& named = last_side.empty() ? m.lex.default_side : last_side;
                    w[j] = named == "left" ? "right" : "left";
                }
            }
            if (!side_here.empty()) last_side = side_here;
            if (!one_here.empty()) one_part = one_here;
            // "hops on one foot", "jumps on his left leg": still a jump, which moves both legs.
            {
                size_t v0 = 0;
                while (v0 < w.size() && m.lex.auxiliaries.count(w[v0])) ++v0;
                const auto* heads = v0 < w.size() ? m.lex.HeadsOf(w[v0]) : nullptr;
                static const std::set<std::string> jumps = {"jump", "hop", "leap", "bounce", "bound"};
                if (heads && jumps.count(heads->front())) {
                    for (size_t j = v0 + 1; j + 1 < w.size(); ++j) {
                        if (w[j] != "on") continue;
                        size_t q = j + 1;
                        while (q < w.size() &&
                               (m.lex.determiners.count(w[q]) || m.lex.sides.count(w[q]) || w[q] == "one"))
                            ++q;
                        const auto it = q < w.size() ? m.lex.part_words.find(w[q]) : m.lex.part_words.end();
                        if (it != m.lex.part_words.end() && it->second.part == "leg" && !it->second.plural) {
                            w.erase(w.begin() + j, w.begin() + q + 1);
                            break;
                        }
                    }
                }
            }
            // "bends forward from the hips", "swings the arm from the shoulder": where the motion pivots,
            // not a part that moves or a place; a bend from the hips or waist is one at the waist.
            for (size_t j = 1; j + 1 < w.size(); ++j) {
                if (w[j] != "from") continue;
                size_t q = j + 1;
                while (q < w.size() && (m.lex.determiners.count(w[q]) || m.lex.sides.count(w[q]))) ++q;
                if (q < w.size() && m.IsPartWord(w[q])) {
                    const PartWord& pw = m.lex.part_words.at(w[q]);
                    const bool torso = pw.part == "torso" || pw.unsided_part == "torso";
                    w.erase(w.begin() + j, w.begin() + q + 1);
                    if (torso) w.insert(w.begin() + j, {"at", "the", "waist"});
                    break;
                }
            }
            // "holds herself up on her right leg", "rests all her weight on her left foot": standing on it.
            if (w.size() > 3 && (m.lex.HeadsOf(w[0]) || m.OpensWithUnknownVerb(w))) {
                static const std::set<std::string> reflexive = {
                    "himself", "herself", "themselves", "oneself", "myself", "yourself", "ourselves"};
                size_t j = 1;
                if (reflexive.count(w[j])) {
                    // "holds herself up / steady / upright on …": a word or two of how before the "on".
                    ++j;
                    for (int q = 0; q < 2 && j < w.size() && w[j] != "on" && w[j] != "onto" &&
                                    !m.IsPartWord(w[j]) && !m.lex.determiners.count(w[j]);
                         ++q)
                        ++j;
                } else {
                    if (w[j] == "all") ++j;
                    if (j < w.size() && w[j] == "the") ++j;
                    j = j < w.size() && w[j] == "weight" ? j + 1 : 0;
                }
                if (j > 1 && j + 1 < w.size() && (w[j] == "on" || w[j] == "onto")) {
                    size_t q = j + 1;
                    while (q < w.size() && (m.lex.determiners.count(w[q]) || m.lex.sides.count(w[q]))) ++q;
                    const auto it = q < w.size() ? m.lex.part_words.find(w[q]) : m.lex.part_words.end();
                    if (it != m.lex.part_words.end() && it->second.part == "leg") {
                        w.erase(w.begin(), w.begin() + j);
                        w.insert(w.begin(), "stand");
                    }
                }
            }
            // A part as the subject of a finite verb ("his left leg kicks forward", "the right arm is
            // raised"): the verb acts on that part ("kick the left leg forward", "raise the right arm").
            if (m.IsAbsolute(w)) {
                size_t e = 0;
                while (e < w.size() && (m.lex.determiners.count(w[e]) || m.lex.sides.count(w[e]) ||
                                        m.IsPartWord(w[e]) || w[e] == "the"))
                    ++e;
                size_t v = e;
                while (v < w.size() && m.lex.auxiliaries.count(w[v])) ++v;
                const auto* heads = v < w.size() ? m.lex.HeadsOf(w[v]) : nullptr;
                if (heads && (v > e || w[v] == ThirdPerson(heads->front()))) {
                    std::vector<std::string> r = {w[v]};
                    r.insert(r.end(), w.begin(), w.begin() + e);
                    r.insert(r.end(), w.begin() + v + 1, w.end());
                    w = std::move(r);
                }
            }
            if (m.IsAbsolute(w)) {
                // "her arms hanging loosely", "arms relaxed", "his left knee raised": an absolute phrase is a
                // "with" phrase without the "with" (what the parts are doing, not a new verb's object).
                w.insert(w.begin(), "with");
            } else if (!c.reused_verb.empty() && !m.UnknownVerbForm(w)) {
                auto v = SplitWords(c.reused_verb);
                w.insert(w.begin(), v.begin(), v.end());
            }
            words[i].push_back(w);
            // A held object's clause ("holding an axe in the right hand") stays with the holding rules.
            // "holds her balance", "holds the pose": a posture kept, not a thing held.
            if (AbstractObjects().count(analyses[i].parsed.object)) {
                analyses[i].parsed.object.clear();
                analyses[i].parsed.contact_part.clear();
            }
            bool holds = !analyses[i].parsed.object.empty();
            for (const auto& ow : SplitWords(analyses[i].parsed.object))
                holds = holds && std::find(w.begin(), w.end(), ow) != w.end();
            if (c.negated || w.empty() || holds) continue;
            // "scratches his head", "covers his face with both hands": the hand moves, not the part touched;
            // the rules know which hand.
            if (const auto* heads = m.lex.HeadsOf(w[0]); heads && !c.assignments.empty()) {
                const auto it = m.lex.verbs.find(heads->front());
                if (it != m.lex.verbs.end() && it->second.acts_on_parts) continue;
                // "holds his right knee": holding a part other than the arm is the hand's act too.
                size_t j = 1;
                while (j < w.size() && (m.lex.determiners.count(w[j]) || m.lex.sides.count(w[j]))) ++j;
                const auto pw = j < w.size() ? m.lex.part_words.find(w[j]) : m.lex.part_words.end();
                if (it != m.lex.verbs.end() && it->second.holds_object && pw != m.lex.part_words.end() &&
                    pw->second.part != "arm" && (j + 1 >= w.size() || w[j + 1] == "with" || w[j + 1] == "in"))
                    continue;
            }
            // An unknown verb and only parts after it ("ducks his head", "poses with her hands") is not
            // matched: its object moves (below), a bare "with" phrase means nothing.
            if (m.OpensWithUnknownVerb(w)) {
                static const std::set<std::string> particles = {"up", "out", "down", "back", "off", "in"};
                size_t from = 1;
                if (from < w.size() && particles.count(w[from])) ++from;
                if (from < w.size() && !m.HasPredicate({w.begin() + from, w.end()})) continue;
            }
            std::vector<std::string> variants = m.Variants(w);
            // A verb neither the inventory nor the lexicon knows, with the body as its object ("shoots his
            // left arm up", "has her arms folded"): what the parts do, as a "with" phrase.
            // A particle right after it goes after the parts ("shoots up his arm" ≈ "with the arm up"); a
            // reading that then says nothing of the parts ("ducks his head" ≈ "with the head") is none.
            if (w.size() > 2 && w[0] != "with" && !m.lex.HeadsOf(w[0])) {
                std::vector<std::string> abs = {"with"};
                size_t from = 1;
                std::string particle;
                static const std::set<std::string> particles = {"up", "out", "down", "back", "off"};
                if (particles.count(w[1])) {
                    from = 2;
                    if (w[1] != "off") particle = w[1];
                }
                if (w[from] == "with") ++from;
                abs.insert(abs.end(), w.begin() + from, w.end());
                if (!particle.empty()) abs.push_back(particle);
                // Only when its object is a body part ("brushes her hair with her hand" is not "with the
                // hand …").
                size_t obj = from;
                while (obj < w.size() &&
                       (m.lex.determiners.count(w[obj]) || m.lex.sides.count(w[obj]) || w[obj] == "the"))
                    ++obj;
                if (obj < w.size() && m.IsPartWord(w[obj]) && m.HasPredicate(abs))
                    for (auto& t : m.Variants(abs)) variants.push_back(t);
            }
            add_piece(i, k, 0, w.size(), 0, variants);
            const auto with = std::find(w.begin() + 1, w.end(), "with");
            if (with != w.end() && with + 1 != w.end() && m.HasPredicate({with, w.end()})) {
                const size_t at = with - w.begin();
                add_piece(i, k, 0, at, 1, m.Variants({w.begin(), w.begin() + at}));
                // The tail as a "with" phrase and as the bare part phrase ("the arms up").
                auto tail = m.Variants({w.begin() + at, w.end()});
                tail.push_back(m.Normalize({w.begin() + at + 1, w.end()}));
                add_piece(i, k, at, w.size(), 2, tail);
            }
        }
    }
    const Eigen::MatrixXf q = texts.empty() ? Eigen::MatrixXf() : m.encoder->EncodeBatch(texts);
    // Every variant against every entry in one product (entries × variants).
    const Eigen::MatrixXf scores = texts.empty() ? Eigen::MatrixXf() : Eigen::MatrixXf(m.emb * q.transpose());

    std::vector<ParsedPrompt> out;
    size_t next_piece = 0;
    for (size_t i = 0; i < prompts.size(); ++i) {
        RuleAnalysis& a = analyses[i];
        std::array<Slot, kNumParts> slots;
        std::vector<std::string> summary;  // third-person canonical texts for an ungrammatical `text`
        std::vector<int> pending_stand;    // unsided "stand on one leg" primitives, applied if no leg moves
        for (size_t k = 0; k < a.clauses.size(); ++k) {
            const RuleClause& c = a.clauses[k];
            std::vector<std::pair<int, double>> matches;  // (entry, score) of the pieces used
            // The whole's match is of another verb and the part before "with" matched nothing ("runs with
            // his arms behind him"): the rules' whole-body defaults of that verb still apply.
            bool verb_unexplained = false;
            std::vector<std::vector<std::string>> movers;
            if (!c.negated && !words[i][k].empty()) {
                std::vector<std::pair<int, double>> found;
                std::vector<size_t> idx;
                while (next_piece < pieces.size() && pieces[next_piece].prompt == i &&
                       pieces[next_piece].clause == k) {
                    const Piece& p = pieces[next_piece];
                    // Part words of this piece only: a piece's own mentions break near ties.
                    RuleClause sub;
                    sub.words = {words[i][k].begin() + p.begin, words[i][k].begin() + p.end};
                    std::vector<std::string> mv;
                    std::set<std::string> places;  // part categories named, but not as movers
                    for (const auto& w : sub.words) {
                        const auto it = m.lex.part_words.find(w);
                        if (it == m.lex.part_words.end()) continue;
                        const std::string cat =
                            it->second.unsided_part.empty() ? it->second.part : it->second.unsided_part;
                        if (std::find(c.movers.begin(), c.movers.end(), it->second.part) != c.movers.end())
                            mv.push_back(it->second.part);
                        else if (std::find(c.movers.begin(), c.movers.end(), cat) != c.movers.end())
                            mv.push_back(cat);
                        else
                            places.insert(it->second.part);
                    }
                    std::pair<int, double> best{-1, -1.0};
                    const bool unknown_verb = !sub.words.empty() && sub.words[0] != "with" &&
                                              !m.lex.HeadsOf(sub.words[0]) && !m.IsPartWord(sub.words[0]) &&
                                              !m.lex.determiners.count(sub.words[0]);
                    for (size_t r = p.text0; r < p.text0 + p.ntexts; ++r) {
                        const auto b = m.BestOf(scores.col(static_cast<Eigen::Index>(r)), mv,
                                                options_.part_margin, -1, &texts[r], unknown_verb, &places,
                                                r > p.text0 ? &texts[p.text0] : nullptr);
                        if (std::getenv("GH_MEANING_TRACE"))
                            std::fprintf(stderr, "  [%zu.%zu g%d] '%s' -> '%s' %.3f\n", i, k, p.group,
                                         texts[r].c_str(),
                                         b.first >= 0 ? m.entries[b.first].text.c_str() : "", b.second);
                        // A variant must beat the fuller one before it, not tie it ("look at the floor" and
                        // "look" both match exactly).
                        if (b.second > best.second + 1e-4) best = b;
                    }
                    found.push_back(best);
                    idx.push_back(next_piece);
                    ++next_piece;
                }
                const double t = options_.threshold;
                const std::vector<size_t> idx_all = idx;
                // The whole clause's match must account for the parts the "with …" tail names ("leap with
                // the arms up": the arms are not the jump's).
                bool tail_unexplained = false;
                if (found.size() == 3 && found[0].first >= 0) {
                    const auto cats = m.Categories(m.entries[found[0].first]);
                    for (size_t w = pieces[idx[2]].begin; w < pieces[idx[2]].end; ++w) {
                        const auto it = m.lex.part_words.find(words[i][k][w]);
                        if (it != m.lex.part_words.end() && !cats.count(it->second.part) &&
                            std::find(c.movers.begin(), c.movers.end(), it->second.part) != c.movers.end())
                            tail_unexplained = true;
                    }
                }
                // Nor may it leave out what the part before "with" does ("sprang into the air with her arms
                // above her head": the jump is not the arms').
                bool head_unexplained = false;
                auto first_word = [](const std::string& x) { return x.substr(0, x.find(' ')); };
                if (found.size() == 3 && found[0].first >= 0 && found[1].first >= 0 &&
                    !m.entries[found[1].first].rest &&
                    first_word(m.entries[found[0].first].text) != first_word(texts[pieces[idx[0]].text0])) {
                    const auto& whole = m.Categories(m.entries[found[0].first]);
                    for (const auto& cat : m.Categories(m.entries[found[1].first]))
                        head_unexplained = head_unexplained || !whole.count(cat);
                }
                if (found.size() == 3 && found[1].second >= t && found[2].second >= t &&
                    (tail_unexplained || head_unexplained ||
                     (found[1].second + found[2].second) / 2 > found[0].second)) {
                    matches = {found[1], found[2]};
                    idx = {idx[1], idx[2]};
                } else if (head_unexplained && found[1].second >= t && found[0].second >= t) {
                    // The whole's match stands for the "with" phrase, the head adds its own ("leans forward
                    // with his hands on the table").
                    matches = {found[1], found[0]};
                    idx = {idx[1], idx[0]};
                } else if (!found.empty() && found[0].second >= t) {
                    matches = {found[0]};
                    idx = {idx[0]};
                    verb_unexplained = found.size() == 3 && found[1].second < t &&
                                       first_word(m.entries[found[0].first].text) !=
                                           first_word(texts[pieces[idx_all[0]].text0]);
                    // A whole-body lexicon verb naming no part, matched as another verb's action ("sits
                    // hunched over" ≈ "lean …", one part's primitive): its own defaults stand beside the
                    // match.
                    if (const auto lv = m.lex.verbs.find(c.verb);
                        c.movers.empty() && lv != m.lex.verbs.end() && lv->second.whole_body &&
                        !c.assignments.empty() && m.entries[found[0].first].composition < 0)
                        verb_unexplained = verb_unexplained ||
                                           first_word(m.entries[found[0].first].text) != first_word(c.verb);
                    // So does a verb of getting about whose clause's match moves no leg ("runs in place
                    // pumping his arms" ≈ "lift the arms up"): the legs still run.
                    if (const auto lv = m.lex.verbs.find(c.verb);
                        lv != m.lex.verbs.end() && lv->second.whole_body && !c.assignments.empty() &&
                        LegsOnlyVerbs().count(first_word(c.verb)) &&
                        !LegsOnlyVerbs().count(first_word(m.entries[found[0].first].text)) &&
                        !m.Categories(m.entries[found[0].first]).count("leg"))
                        verb_unexplained = true;
                    if (tail_unexplained && found[2].second >= t) {  // "leaps with his arms up"
                        matches.push_back(found[2]);
                        idx.push_back(idx_all[2]);
                    }
                } else if (found.size() == 3 && found[2].second >= t) {
                    // A verb the inventory lacks before "with": the "with" phrase still says what the parts
                    // do ("waits with his hands on his hips").
                    matches = {found[2]};
                    idx = {idx[2]};
                }
                // A bare verb ("a man is stretching") matched to a phrasing about one part ("stretch the arm
                // forward"): the inventory's choice of part is no reading of it; the lexicon's verb says
                // more.
                if (matches.size() == 1 && c.movers.empty()) {
                    const auto& ws = words[i][k];
                    size_t v = 0;
                    while (v < ws.size() && m.lex.auxiliaries.count(ws[v])) ++v;
                    bool bare = v < ws.size();
                    for (size_t q = v + 1; q < ws.size(); ++q) bare = bare && m.lex.manner_words.count(ws[q]);
                    const auto* heads = v < ws.size() ? m.lex.HeadsOf(ws[v]) : nullptr;
                    const auto verb = heads ? m.lex.verbs.find(heads->front()) : m.lex.verbs.end();
                    bool names_part = false;
                    for (const auto& x : SplitWords(m.entries[matches[0].first].text))
                        names_part = names_part || m.IsPartWord(x);
                    // Only where the lexicon's verb moves that part too, and more ("balances" stays the
                    // inventory's stance, not the lexicon's arms).
                    bool covers = verb != m.lex.verbs.end() && !verb->second.parts.empty();
                    std::set<std::string> lex_cats;
                    if (covers)
                        for (const auto& [part, text] : verb->second.parts)
                            lex_cats.insert(Category(PartIndex(part)));
                    for (const auto& cat : m.Categories(m.entries[matches[0].first]))
                        covers = covers && lex_cats.count(cat);
                    covers = covers && lex_cats.size() > m.Categories(m.entries[matches[0].first]).size();
                    // Or where the inventory's phrasings of that verb move different parts ("turn the head
                    // to …", "turn the upper body to …"): "turns to the left" is the lexicon's body turn.
                    bool ambiguous = false;
                    if (bare && names_part && verb != m.lex.verbs.end() && !verb->second.parts.empty()) {
                        const std::string vb = m.Normalize({ws[v]});
                        std::set<std::set<std::string>> seen;
                        for (const auto& e : m.entries)
                            if (!e.rest && e.text.substr(0, e.text.find(' ')) == vb)
                                seen.insert(m.Categories(e));
                        ambiguous = seen.size() > 1;
                    }
                    if (bare && (covers || ambiguous) && names_part) matches.clear();
                }
                // A lexicon "do …" phrase ("does jumping jacks", "does a cartwheel") that the match does not
                // name is that phrase, not the inventory's nearest verb ("jump").
                if (!matches.empty() && c.movers.empty() && c.verb.rfind("do ", 0) == 0 &&
                    !c.assignments.empty()) {
                    const auto vw = SplitWords(c.verb);
                    bool named = false;
                    for (const auto& [e, sc] : matches)
                        for (const auto& x : SplitWords(m.entries[e].text)) named = named || (x == vw.back());
                    if (!named) matches.clear();
                }
                // A lexicon verb the inventory lacks ("lies down", "dances", "sways"), naming no part, is not
                // re-read as another verb's action ("kneel down"): its own defaults stand.
                if (!matches.empty() && c.movers.empty()) {
                    const auto& ws = words[i][k];
                    size_t v = 0;
                    while (v < ws.size() && m.lex.auxiliaries.count(ws[v])) ++v;
                    const auto* heads = v < ws.size() ? m.lex.HeadsOf(ws[v]) : nullptr;
                    if (heads && !m.inv.verbs.count(heads->front()) && !m.synonyms.count(heads->front()) &&
                        !c.assignments.empty()) {
                        bool own = false;
                        for (const auto& [e, sc] : matches)
                            own = own || first_word(m.entries[e].text) == heads->front();
                        if (!own) matches.clear();
                    }
                }
                for (size_t j = 0; j < matches.size(); ++j) {
                    const Piece& p = pieces[idx[j]];
                    RuleClause sub = c;
                    sub.words = {words[i][k].begin() + p.begin, words[i][k].begin() + p.end};
                    const Entry& e = m.entries[matches[j].first];
                    const SideInfo si = Sides(sub, m.lex);
                    if (e.composition >= 0) {
                        const motion::Composition* cp = &m.inv.compositions[e.composition];
                        // The side word's limb ("with the right foot" → leg); empty when it names none.
                        const std::string side_cat = m.SideCategory(sub.words);
                        // A whole-body composition led by one side ("steps forward with the right foot"): its
                        // mirror when the side word names the other one.
                        if (cp->part == "body" && cp->side != Side::kNone && si.sides.size() == 1 &&
                            !si.both && cp->side != si.sides.front() && cp->mirror >= 0)
                            cp = &m.inv.compositions[cp->mirror];
                        const auto& comp = *cp;
                        const int prio = comp.part == "body" ? 1 : 2;
                        // One side word and no "both": a two-sided arm composition on that side only
                        // ("flexes his right biceps"), and a whole-body one on that side of the limb the
                        // side word names ("steps forward with the right foot", "kneels down on his left
                        // knee").
                        const bool one_side =
                            si.sides.size() == 1 && !si.both && (comp.part != "body" || !side_cat.empty());
                        // A whole-body composition moves the arms only when the clause names them ("marches
                        // on the spot" is no arm swing; "marches swinging his arms" is).
                        const bool arms_named =
                            std::find(c.movers.begin(), c.movers.end(), "arm") != c.movers.end();
                        // Matched from another verb and naming parts ("swings both arms" ≈ "walk while
                        // swinging the arms"): only the parts named move.
                        std::set<std::string> named;
                        for (const auto& x : sub.words) {
                            const auto it = m.lex.part_words.find(x);
                            if (it != m.lex.part_words.end() && std::find(c.movers.begin(), c.movers.end(),
                                                                          it->second.part) != c.movers.end())
                                named.insert(it->second.part);
                        }
                        const std::string& ptext = texts[p.text0];
                        bool own_verb = false;
                        const std::string pverb = ptext.substr(0, ptext.find(' '));
                        // The composition named as a noun after a determiner ("drops into a squat", "gets
                        // into a crouch") is its own verb too.
                        std::set<std::string> nouns;
                        for (size_t q = 1; q < sub.words.size(); ++q)
                            if (m.lex.determiners.count(sub.words[q - 1]) || sub.words[q - 1] == "the" ||
                                (q >= 2 && m.lex.determiners.count(sub.words[q - 2])))
                                nouns.insert(sub.words[q]);
                        for (const auto& tp : comp.phrasing_templates) {
                            const std::string cverb = tp.substr(0, tp.find(' '));
                            // Verbs of getting about are one class ("jogging with arms pumping" is a walk).
                            own_verb = own_verb || cverb == pverb || nouns.count(cverb) ||
                                       (LegsOnlyVerbs().count(cverb) && LegsOnlyVerbs().count(pverb));
                        }
                        const bool only_named = comp.part == "body" && !own_verb && !named.empty();
                        for (int part = 0; part < kNumParts; ++part) {
                            if (comp.parts[part] == m.inv.rest[part]) continue;
                            if (comp.part == "body" && !arms_named && Category(part) == std::string("arm"))
                                continue;
                            if (only_named && !named.count(Category(part))) continue;
                            if (one_side && Sided(part) && PartSide(part) != si.sides.front() &&
                                (comp.part != "body" || side_cat == Category(part)))
                                continue;
                            const std::string txt = m.inv.primitives[comp.parts[part]].phrasings.front();
                            Add(&slots, part, prio, txt);
                        }
                        if (!comp.phrasings.empty()) summary.push_back(comp.phrasings.front());
                        continue;
                    }
                    const auto& def = m.inv.primitives[e.primitive];
                    std::vector<int> prims;
                    if (Sided(def.part)) {
                        if (e.both || (si.both && !e.other_first)) {
                            prims = {e.primitive, def.mirror};
                        } else {
                            Side s = si.sides.empty() ? Side::kRight : si.sides.front();
                            bool on_side = si.on_side;
                            if (si.limb != Side::kNone) s = si.limb, on_side = si.limb_on;
                            if (m.StandsOnOther(def) && si.sides.empty() && !e.both) {
                                // "stands on one foot": which leg is lifted is for another clause to say
                                // ("…, his left knee raised"); the default side only if none does.
                                pending_stand.push_back(s == def.side ? e.primitive : def.mirror);
                                continue;
                            }
                            if (m.StandsOnOther(def) && !si.sides.empty()) {
                                // "stand on the {other} leg": the side one stands on is not the one lifted,
                                // whichever phrasing matched ("stands on the left foot only").
                                s = on_side ? Opposite(s) : s;
                            } else if (e.other_first) {
                                s = si.sides.empty() ? Side::kRight : Opposite(s);
                            }
                            prims = {s == def.side ? e.primitive : def.mirror};
                        }
                    } else if (def.side != Side::kNone && !si.sides.empty() && si.sides.front() != def.side) {
                        prims = {def.mirror};  // "look to the right": the mirrored direction
                    } else {
                        prims = {e.primitive};
                    }
                    for (int pi : prims) {
                        const auto& prim = m.inv.primitives[pi];
                        if (prim.rest || e.rest) {
                            Add(&slots, prim.part, 3, kDoNothing);  // an explicit rest: stays still
                        } else {
                            Add(&slots, prim.part, 2, prim.phrasings.front());
                            summary.push_back(prim.phrasings.front());
                        }
                    }
                }
            }
            if (!matches.empty() && !verb_unexplained) continue;
            // No inventory match (or negated): what the rules gave this clause; a verb of getting about
            // moves the legs only, unless the clause names more ("runs along the beach").
            bool legs_only = false;
            for (const auto& x : c.words) {
                const auto* heads = m.lex.HeadsOf(x);
                if (!heads) continue;
                legs_only = LegsOnlyVerbs().count(heads->front()) > 0;
                break;
            }
            // The head that only follows a bend ("bends down", "bows", "touches his toes": look down).
            bool bend_torso = false;
            for (const auto& asg : c.assignments)
                bend_torso = bend_torso || (asg.part == "torso" && asg.priority == 1 &&
                                            asg.text.find("bend") != std::string::npos);
            for (const auto& asg : c.assignments) {
                const int p = PartIndex(asg.part);
                if (p < 0 || (verb_unexplained && asg.priority != 1)) continue;
                // A whole-body bend moves the head only when the clause names it: the inventory's bends and
                // bows keep the head with the torso ("bends down to touch his toes").
                const bool named = std::find(c.movers.begin(), c.movers.end(), Category(p)) != c.movers.end();
                if (asg.priority == 1 && !named &&
                    ((legs_only && Category(p) != std::string("leg")) || (p == 0 && bend_torso)))
                    continue;
                Add(&slots, p, asg.priority, asg.text);
            }
            if (c.assignments.empty() && !c.negated) {
                for (const auto& [p, text] : m.ObjectParts(words[i][k])) Add(&slots, p, 2, text);
                for (const auto& [p, text] : m.PlacedParts(words[i][k])) Add(&slots, p, 2, text);
            }
        }
        if (!pending_stand.empty()) {
            const bool leg_moves = !slots[4].texts.empty() || !slots[5].texts.empty();
            if (!leg_moves) {
                const auto& prim = m.inv.primitives[pending_stand.front()];
                Add(&slots, prim.part, 2, prim.phrasings.front());
                summary.push_back(prim.phrasings.front());
            }
        }
        // Pieces of clauses skipped above (none expected) must not shift the next prompt's pieces.
        while (next_piece < pieces.size() && pieces[next_piece].prompt == i) ++next_piece;

        ParsedPrompt r = a.parsed;
        r.backend = "meaning";
        for (int p = 0; p < kNumParts; ++p) {
            const Slot& s = slots[p];
            if (s.texts.empty() || s.texts.front() == kDoNothing) {
                r.part_texts[p] = kDoNothing;
                continue;
            }
            r.part_texts[p] = s.texts.front();
            for (size_t k = 1; k < s.texts.size(); ++k) r.part_texts[p] += " and " + s.texts[k];
        }
        // "a person both hands on …": when the generalised text does not go on with a verb, say what moves.
        const std::vector<std::string> tw = SplitWords(r.text);
        const bool verb_next = tw.size() > 2 && (m.lex.HeadsOf(tw[2]) || m.lex.auxiliaries.count(tw[2]) ||
                                                 m.lex.negation_triggers.count(tw[2]));
        if (!verb_next && !summary.empty()) {
            std::string t = "a person";
            for (size_t k = 0; k < summary.size(); ++k) {
                auto w = SplitWords(summary[k]);
                w[0] = ThirdPerson(w[0]);
                if (const auto it = m.inv.verbs.find(SplitWords(summary[k])[0]); it != m.inv.verbs.end())
                    w[0] = it->second[0];
                t += (k == 0 ? " " : " and ") + JoinWords(w);
            }
            r.text = t;
        }
        if (head_) ApplyHead(a.clauses, &r);
        out.push_back(std::move(r));
    }
    return out;
}

std::vector<CalibrationRow> MeaningCalibration(const Lexicon& lexicon, const MeaningOptions& options) {
    MeaningParser parser(lexicon, options);
    (void)parser;
    const std::string actions = motion::ResolveActionInventoryPath(options.actions_path);
    const std::string minilm = text::ResolveMiniLmDir(options.minilm_dir);
    std::shared_ptr<const MeaningParser::Impl> impl;
    {
        std::lock_guard<std::mutex> lock(cache_mutex);
        impl = cache[actions + "\n" + lexicon.source + "\n" + minilm].lock();
    }
    const auto& m = *impl;
    // Positives: every train phrasing against the others (its own entry left out).
    struct Sample {
        double score;
        bool right;  // the match names the right parts
    };
    std::vector<Sample> pos, neg;
    for (int i = 0; i < static_cast<int>(m.entries.size()); ++i) {
        const auto [best, score] = m.Best(m.emb.row(i).transpose(), {}, 0, i);
        pos.push_back({score, m.Categories(m.entries[best]) == m.Categories(m.entries[i]) &&
                                  m.entries[best].rest == m.entries[i].rest});
    }
    // Negatives: lexicon verbs whose default parts (as categories) no inventory entry moves the same way.
    std::vector<std::string> texts;
    std::vector<std::set<std::string>> want;
    std::set<std::set<std::string>> inventory_sets;
    for (const auto& e : m.entries) inventory_sets.insert(m.Categories(e));
    for (const auto& [key, v] : lexicon.verbs) {
        if (v.parts.empty()) continue;
        std::set<std::string> cats;
        for (const auto& [part, t] : v.parts) cats.insert(Category(PartIndex(part)));
        if (inventory_sets.count(cats)) continue;
        texts.push_back(m.Normalize(SplitWords(key)));
        want.push_back(cats);
    }
    if (!texts.empty()) {
        const Eigen::MatrixXf q = m.encoder->EncodeBatch(texts);
        for (size_t i = 0; i < texts.size(); ++i) {
            const auto [best, score] = m.Best(q.row(i).transpose(), {}, 0);
            neg.push_back({score, m.Categories(m.entries[best]) == want[i]});
        }
    }
    std::vector<CalibrationRow> rows;
    for (int k = 30; k <= 90; ++k) {
        CalibrationRow r;
        r.threshold = k / 100.0;
        r.positives = static_cast<int>(pos.size());
        r.negatives = static_cast<int>(neg.size());
        for (const auto& s : pos) r.positives_right += s.score >= r.threshold && s.right;
        for (const auto& s : neg) r.negatives_right += s.score < r.threshold || s.right;
        r.accuracy = double(r.positives_right + r.negatives_right) / std::max(1, r.positives + r.negatives);
        rows.push_back(r);
    }
    return rows;
}

}  // namespace gh::parse
