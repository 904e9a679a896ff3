#include "parse/rule_parser.h"

#include <algorithm>
#include <cctype>
#include <map>
#include <set>
#include <string_view>

#include "io/error.h"

namespace gh::parse {
namespace {

struct Token {
    std::string orig;           // as typed (for the appearance text)
    std::string low;            // ASCII-lowercased, what the rules match
    size_t begin = 0, end = 0;  // byte span in the prompt; synthetic tokens have begin == end
};

// `w` ends with `suffix` after a stem of at least `stem` letters ("is" has no -s ending after a stem of 2).
bool EndsAfterStem(const std::string& w, std::string_view suffix, size_t stem) {
    return w.size() >= suffix.size() + stem &&
           w.compare(w.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool IsPunct(const std::string& t) {
    return t == "," || t == ";" || t == "." || t == "!" || t == "?" || t == ":";
}

std::vector<Token> Tokenize(std::string_view s) {
    std::vector<Token> out;
    size_t i = 0;
    auto word_char = [](unsigned char c) { return std::isalnum(c) || c == '\'' || c == '-' || c >= 0x80; };
    while (i < s.size()) {
        unsigned char c = s[i];
        if (word_char(c)) {
            size_t j = i;
            while (j < s.size() && word_char(static_cast<unsigned char>(s[j]))) ++j;
            Token t;
            t.orig = std::string(s.substr(i, j - i));
            // Quotes and dangling hyphens around a word are noise ("'wave'", "- kick").
            while (!t.orig.empty() && (t.orig.front() == '\'' || t.orig.front() == '-'))
                t.orig.erase(0, 1), ++i;
            while (!t.orig.empty() && (t.orig.back() == '\'' || t.orig.back() == '-')) t.orig.pop_back();
            if (!t.orig.empty()) {
                t.low = t.orig;
                for (auto& ch : t.low) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
                t.begin = i;
                t.end = i + t.orig.size();
                out.push_back(std::move(t));
            }
            i = j;
        } else if (c == ',' || c == ';' || c == '.' || c == '!' || c == '?' || c == ':') {
            out.push_back({std::string(1, c), std::string(1, c), i, i + 1});
            ++i;
        } else {
            ++i;  // whitespace, quotes, brackets
        }
    }
    return out;
}

Token Synthetic(const std::string& word) { return {word, word, 0, 0}; }

std::string Join(const std::vector<std::string>& words) {
    std::string out;
    for (const auto& w : words) {
        if (w.empty()) continue;
        if (!out.empty() && !IsPunct(w)) out += ' ';
        out += w;
    }
    return out;
}

struct VerbMatch {
    const VerbEntry* verb = nullptr;
    size_t begin = 0, end = 0;
};

struct Mention {
    size_t begin = 0, end = 0;  // token span, including a determiner and side word before the part word
    std::string part;           // head, torso, arm, leg
    std::string side;           // left, right, both, or empty
    std::string word;           // singular part word ("hand")
    bool plural = false;
    bool mover = true;  // false for a location ("above the head")
};

struct Slot {
    int priority = 0;  // 0 nothing, 1 whole-body default, 2 explicit, 3 negated (do nothing)
    std::vector<std::string> texts;
};

class Parse1 {
  public:
    Parse1(const Lexicon& lex, std::string_view prompt, std::vector<RuleClause>* clauses = nullptr)
        : lex_(lex), prompt_(prompt), clauses_(clauses) {}
    ParsedPrompt Run();

  private:
    bool Is(const std::set<std::string>& set, size_t i, const std::vector<Token>& t) const {
        return i < t.size() && set.count(t[i].low) > 0;
    }
    bool IsDet(const std::vector<Token>& t, size_t i) const { return Is(lex_.determiners, i, t); }
    bool IsSeparator(const std::vector<Token>& t, size_t i) const {
        return IsPunct(t[i].low) || lex_.clause_separators.count(t[i].low) > 0;
    }
    // A finite or -ing verb inside a clause starts another one ("holding an axe walks forward"); base and
    // past forms do not, since they are often adjectives there ("with arms open", "with arms crossed").
    bool StartsNewClause(const std::vector<Token>& t, size_t start, size_t i) const {
        const VerbMatch m = MatchVerb(t, i, t.size());
        if (!m.verb) return false;
        const std::string& head = m.verb->words[0];
        const std::string& w = t[i].low;
        const bool ing = w.size() >= 4 && w.compare(w.size() - 3, 3, "ing") == 0;
        if (w != ThirdPerson(head) && !ing) return false;
        // "with her hands resting on her hips", "her palms pressing together", "his left leg kicks": a verb
        // right after a body part that opens the clause (or, for an -ing, that a "with" opened) is what that
        // part does, not a new clause.
        const PartWord* pw = nullptr;
        if (i > start && lex_.part_words.count(t[i - 1].low)) {
            size_t b = i - 1;
            while (b > start &&
                   (IsDet(t, b - 1) || lex_.sides.count(t[b - 1].low) || MatchPartWord(t, b - 1, i, &pw)))
                --b;
            // Not when that part is a place ("with hands behind head staring up": the hands do not stare).
            const bool place = b > start && Is(lex_.location_prepositions, b - 1, t);
            if (b == start) return false;
            for (size_t j = start; j < b && ing && !place; ++j)
                if (t[j].low == "with") return false;
        }
        const VerbMatch before = MatchVerb(t, i - 1, t.size());
        if (before.verb && before.end > i) return false;  // "does jumping jacks" is one phrase
        const std::string& prev = t[i - 1].low;
        return !lex_.negation_triggers.count(prev) && !lex_.keep_verbs.count(prev) &&
               !lex_.auxiliaries.count(prev) && !IsPunct(prev) && !lex_.clause_separators.count(prev) &&
               prev != "to" && prev != "by";
    }
    VerbMatch MatchVerb(const std::vector<Token>& t, size_t i, size_t end) const;
    VerbMatch FindVerb(const std::vector<Token>& t, size_t begin, size_t end) const;
    // A part word at i (one or two tokens); returns its length, 0 if none.
    size_t MatchPartWord(const std::vector<Token>& t, size_t i, size_t end, const PartWord** pw) const;
    std::vector<Mention> FindMentions(const std::vector<Token>& t, size_t begin, size_t end,
                                      const VerbMatch& vm) const;
    std::string Words(const std::vector<Token>& t, size_t begin, size_t end) const;
    std::string OrigSpan(const std::vector<Token>& t, size_t begin, size_t end) const;
    void Add(const std::string& part, int priority, const std::string& text);
    void RemoveAppearance(std::vector<Token>& motion);
    void RewriteWithObject(std::vector<Token>& t) const;
    void Clause(const std::vector<Token>& t, size_t begin, size_t end);

    const Lexicon& lex_;
    std::string_view prompt_;
    std::vector<RuleClause>* clauses_;  // filled when not null
    std::vector<std::string> appearance_;
    std::array<Slot, kNumParts> slots_;
    const VerbEntry* last_verb_ = nullptr;
    bool last_negated_ = false;
    std::vector<std::pair<std::string, std::string>> last_said_;  // (part, "the left arm")
    std::string object_, object_np_, contact_;
};

VerbMatch Parse1::MatchVerb(const std::vector<Token>& t, size_t i, size_t end) const {
    VerbMatch best;
    // "does a kick", "performs a bow": the noun names the action.
    static const std::set<std::string> light = {"do",      "does",     "doing",      "did",
                                                "perform", "performs", "performing", "performed"};
    if (light.count(t[i].low) && i + 2 < end && (t[i + 1].low == "a" || t[i + 1].low == "an")) {
        for (const auto& [key, e] : lex_.verbs) {
            if (e.words.size() == 1 && e.words[0] == t[i + 2].low) return {&e, i, i + 3};
        }
    }
    const auto* heads = lex_.HeadsOf(t[i].low);
    if (!heads) return best;
    // A verb form right after a determiner is a noun or adjective ("a bow", "an open jacket").
    if (i > 0 && IsDet(t, i - 1)) return best;
    for (const auto& [key, e] : lex_.verbs) {
        if (std::find(heads->begin(), heads->end(), e.words[0]) == heads->end()) continue;
        size_t j = i + 1;
        bool ok = true;
        for (size_t w = 1; w < e.words.size() && ok; ++w) {
            while (j < end && t[j].low != e.words[w] && IsDet(t, j)) ++j;  // "touches his toes"
            if (j < end && t[j].low == e.words[w]) {
                ++j;
            } else {
                ok = false;
            }
        }
        if (ok && (!best.verb || e.words.size() > best.verb->words.size())) best = {&e, i, j};
    }
    return best;
}

VerbMatch Parse1::FindVerb(const std::vector<Token>& t, size_t begin, size_t end) const {
    for (size_t i = begin; i < end; ++i) {
        VerbMatch m = MatchVerb(t, i, end);
        if (m.verb) return m;
    }
    return {};
}

size_t Parse1::MatchPartWord(const std::vector<Token>& t, size_t i, size_t end, const PartWord** pw) const {
    if (i + 1 < end) {
        auto it = lex_.part_words.find(t[i].low + " " + t[i + 1].low);
        if (it != lex_.part_words.end()) {
            *pw = &it->second;
            return 2;
        }
    }
    auto it = lex_.part_words.find(t[i].low);
    if (it == lex_.part_words.end()) return 0;
    *pw = &it->second;
    return 1;
}

std::vector<Mention> Parse1::FindMentions(const std::vector<Token>& t, size_t begin, size_t end,
                                          const VerbMatch& vm) const {
    std::vector<Mention> out;
    for (size_t i = begin; i < end; ++i) {
        if (vm.verb && i >= vm.begin && i < vm.end) continue;  // "balance on one leg" is the verb itself
        const PartWord* pw = nullptr;
        const size_t len = MatchPartWord(t, i, end, &pw);
        if (!len) continue;
        Mention m;
        m.begin = i;
        m.end = i + len;
        m.word = pw->singular;
        m.plural =
            pw->plural && !(i > begin && (t[i - 1].low == "a" || t[i - 1].low == "an"));  // "a thumbs up"
        m.part = pw->part;
        if (i > begin && lex_.sides.count(t[i - 1].low)) {
            m.side = lex_.sides.at(t[i - 1].low);
            m.begin = i - 1;
        }
        const bool has_det = m.begin > begin && IsDet(t, m.begin - 1);
        if (has_det) --m.begin;
        if (pw->needs_determiner && !has_det && m.side.empty()) continue;
        if (m.side.empty() && !pw->unsided_part.empty()) m.part = pw->unsided_part;
        if (m.part != "arm" && m.part != "leg") m.side.clear();
        m.mover = !(m.begin > begin && Is(lex_.location_prepositions, m.begin - 1, t));
        // "hops on the right foot" is the foot moving; "puts his hands on his knees" is a place.
        if (!m.mover && m.part == "leg" && t[m.begin - 1].low == "on" && out.empty()) m.mover = true;
        // "carries a tray on his left hand": the hand that holds.
        // So is "balances a tray on his right hand": a named object before it.
        bool object_before = false;
        for (size_t j = vm.verb ? vm.end : m.begin; j < m.begin && !object_before; ++j)
            object_before = lex_.objects.count(t[j].low) > 0;
        if (!m.mover && m.part == "arm" && vm.verb && (vm.verb->holds_object || object_before) &&
            t[m.begin - 1].low == "on")
            m.mover = true;
        out.push_back(m);
        i = m.end - 1;
    }
    return out;
}

std::string Parse1::Words(const std::vector<Token>& t, size_t begin, size_t end) const {
    std::vector<std::string> w;
    for (size_t i = begin; i < end && i < t.size(); ++i) {
        if (IsPunct(t[i].low)) continue;
        w.push_back(lex_.possessives.count(t[i].low) ? "the" : t[i].low);
    }
    return Join(w);
}

std::string Parse1::OrigSpan(const std::vector<Token>& t, size_t begin, size_t end) const {
    while (end > begin && IsPunct(t[end - 1].low)) --end;
    while (begin < end && IsPunct(t[begin].low)) ++begin;
    if (begin >= end) return "";
    if (t[begin].end > t[begin].begin && t[end - 1].end > t[end - 1].begin)
        return std::string(prompt_.substr(t[begin].begin, t[end - 1].end - t[begin].begin));
    std::vector<std::string> w;
    for (size_t i = begin; i < end; ++i) w.push_back(t[i].orig);
    return Join(w);
}

void Parse1::Add(const std::string& part, int priority, const std::string& text) {
    const int p = PartIndex(part);
    if (p < 0 || text.empty()) return;
    if (clauses_ && !clauses_->empty()) clauses_->back().assignments.push_back({part, priority, text});
    Slot& s = slots_[p];
    if (priority < s.priority) return;
    if (priority > s.priority) {
        s.priority = priority;
        s.texts.clear();
    }
    if (std::find(s.texts.begin(), s.texts.end(), text) == s.texts.end()) s.texts.push_back(text);
}

// Drops "wearing a red suit", "dressed as a knight", "in a black coat" from the motion and keeps them as
// appearance: they describe the look, which seed 002 / the SDS prompt use, not the pose.
void Parse1::RemoveAppearance(std::vector<Token>& m) {
    std::vector<Token> kept;
    for (size_t j = 0; j < m.size();) {
        size_t k = j;
        if (lex_.appearance_markers.count(m[j].low)) {
            k = j + 1;
            while (k < m.size() && !IsPunct(m[k].low) && !lex_.negation_triggers.count(m[k].low) &&
                   !MatchVerb(m, k, m.size()).verb)
                ++k;
        } else if ((m[j].low == "in" || m[j].low == "with") && j + 1 < m.size()) {
            size_t q = j + 1;
            if (IsDet(m, q)) ++q;
            while (q < m.size() && lex_.colors.count(m[q].low)) ++q;
            if (q < m.size() && lex_.clothing.count(m[q].low)) {
                k = q + 1;
                while (k < m.size() && (lex_.clothing.count(m[k].low) || lex_.colors.count(m[k].low))) ++k;
            }
        }
        if (k == j) {
            kept.push_back(m[j++]);
            continue;
        }
        size_t e = k;
        if (e > j + 1 && m[e - 1].low == "and") --e;  // "wearing a hat and waves": the "and" joins motions
        appearance_.push_back(OrigSpan(m, j, e));
        // A comma that opened the aside goes with it ("Iron Man, wearing a suit, kicks").
        if (!kept.empty() && kept.back().low == "," && k < m.size() && m[k].low == ",") ++k;
        j = k;
    }
    m = std::move(kept);
}

// "with an axe in his right hand" (anywhere) becomes its own clause "hold an axe in the right hand", so the
// held object and its contact part are found by the holding rules.
void Parse1::RewriteWithObject(std::vector<Token>& t) const {
    for (size_t j = 0; j + 3 < t.size(); ++j) {
        if (t[j].low != "with" || !IsDet(t, j + 1)) continue;
        size_t k = j + 2;
        const PartWord* pw = nullptr;
        while (k < t.size() && k < j + 6 && t[k].low != "in" && !IsPunct(t[k].low) &&
               !MatchPartWord(t, k, t.size(), &pw))
            ++k;
        if (k >= t.size() || t[k].low != "in" || k == j + 2) continue;
        size_t h = k + 1;
        while (h < t.size() && (IsDet(t, h) || lex_.sides.count(t[h].low))) ++h;
        if (h >= t.size() || !MatchPartWord(t, h, t.size(), &pw) || pw->part != "arm") continue;
        std::vector<Token> rep = {Synthetic(","), Synthetic("hold")};
        rep.insert(rep.end(), t.begin() + j + 1, t.begin() + h + 1);
        rep.push_back(Synthetic(","));
        t.erase(t.begin() + j, t.begin() + h + 1);
        t.insert(t.begin() + j, rep.begin(), rep.end());
        return;
    }
}

void Parse1::Clause(const std::vector<Token>& t, size_t begin, size_t end) {
    VerbMatch vm = FindVerb(t, begin, end);
    std::vector<Mention> mentions = FindMentions(t, begin, end, vm);
    // "scratches his head": the hand acts on the head, which only says where. So does a holding verb
    // whose object is a part other than the arm ("holds his right knee", "holds her head in both hands").
    // Not when more is said of the part ("holds his left foot up behind him" is a posture).
    const bool holds_part = vm.verb && vm.verb->holds_object && !mentions.empty() &&
                            mentions.front().begin <= vm.end + 1 && mentions.front().part != "arm" &&
                            (mentions.front().end >= end || t[mentions.front().end].low == "with" ||
                             t[mentions.front().end].low == "in" || IsPunct(t[mentions.front().end].low));
    if (vm.verb && (vm.verb->acts_on_parts || holds_part)) {
        for (auto& m : mentions) {
            // An arm before the verb is what acts ("hands pressed together", "palms pressed to the wall").
            if (m.part == "arm" && m.end <= vm.begin) continue;
            // The hands themselves as the object ("rubs her hands together", "cups his hands") move.
            static const std::set<std::string> hands = {"hand", "palm", "finger", "fist", "thumb"};
            if (m.begin == vm.end && hands.count(m.word)) continue;
            if (m.part != "arm" || m.begin == begin ||
                (t[m.begin - 1].low != "with" && !(holds_part && t[m.begin - 1].low == "in")))
                m.mover = false;
        }
    }
    bool negated = false, keep = false, still = false;
    for (size_t i = begin; i < end; ++i) {
        const std::string& w = t[i].low;
        if (lex_.negation_triggers.count(w) || (w.size() > 3 && w.compare(w.size() - 3, 3, "n't") == 0))
            negated = true;
        if (lex_.keep_verbs.count(w) || w == "stay" || w == "stays" || w == "remain" || w == "remains")
            keep = true;
        if (lex_.still_words.count(w)) still = true;
    }
    // "keeps himself steady on his left foot" keeps a stance, not the parts still.
    bool reflexive = false;
    for (size_t i = begin; i < end; ++i)
        reflexive = reflexive || t[i].low == "himself" || t[i].low == "herself" || t[i].low == "themselves" ||
                    t[i].low == "yourself" || t[i].low == "oneself";
    negated = negated || (keep && still && !reflexive);
    // "without moving the arms and [without moving the] legs"
    if (!vm.verb && !negated && last_negated_ && !mentions.empty()) negated = true;
    last_negated_ = negated;
    if (clauses_) {
        RuleClause c;
        for (size_t i = begin; i < end; ++i) {
            if (!IsPunct(t[i].low)) c.words.push_back(lex_.possessives.count(t[i].low) ? "the" : t[i].low);
        }
        c.has_verb = vm.verb != nullptr;
        if (vm.verb) c.verb = vm.verb->key;
        c.negated = negated;
        for (const auto& m : mentions) {
            if (!m.mover) continue;
            c.movers.push_back(m.part);
            c.plural = c.plural || m.plural || m.side == "both";
        }
        if (!vm.verb && !negated && last_verb_) c.reused_verb = last_verb_->key;
        clauses_->push_back(std::move(c));
    }
    if (!vm.verb && !negated) {
        if (!last_verb_) return;
        vm = {last_verb_, begin, begin};  // "raises the left arm and [raises] the right leg"
    }
    if (vm.verb && !negated) last_verb_ = vm.verb;
    const VerbEntry* verb = vm.verb;

    // A held or acted-on object: the noun phrase after the verb.
    std::string np;
    if (verb && !negated && object_.empty()) {
        size_t a = vm.end, b = vm.end;
        const PartWord* pw = nullptr;
        static const std::set<std::string> stops = {"in",    "with",   "on",   "using", "by",
                                                    "over",  "above",  "to",   "at",    "up",
                                                    "under", "behind", "into", "onto",  "toward"};
        // A side word before a part is the part's ("holds his left arm out"), not the object's.
        while (b < end && !stops.count(t[b].low) && !MatchPartWord(t, b, end, &pw) && !IsPunct(t[b].low) &&
               !(lex_.sides.count(t[b].low) && b + 1 < end && MatchPartWord(t, b + 1, end, &pw)))
            ++b;
        bool named = verb->holds_object;
        for (size_t i = a; i < b && !named; ++i) named = lex_.objects.count(t[i].low) > 0;
        if (named && b > a && b - a <= 5) {
            std::vector<std::string> w;
            for (size_t i = a; i < b; ++i) {
                if (!IsDet(t, i)) w.push_back(t[i].low);
            }
            // Reflexives are the body itself, never a held thing ("holds herself up on her right leg").
            static const std::set<std::string> pronouns = {
                "it",      "them",   "this",    "that",   "something", "up",         "himself",
                "herself", "itself", "oneself", "myself", "yourself",  "themselves", "ourselves"};
            // "shifts all her weight onto her left leg": the body's weight, not a thing held.
            const bool body_weight =
                !w.empty() && w.back() == "weight" && b >= a + 2 && lex_.possessives.count(t[b - 2].low);
            // "holds herself steady": a reflexive and how, never a thing.
            static const std::set<std::string> reflexives = {
                "himself", "herself", "itself", "oneself", "myself", "yourself", "themselves", "ourselves"};
            const bool reflexive = !w.empty() && reflexives.count(w[0]);
            if (!w.empty() && !(w.size() == 1 && pronouns.count(w[0])) && !body_weight && !reflexive) {
                object_ = Join(w);
                np = Words(t, a, b);
                if (!IsDet(t, a)) np = "the " + np;
                object_np_ = np;
            }
        }
    }

    const std::string vtext = [&] {
        std::string s;
        for (const auto& w : verb ? verb->words : std::vector<std::string>{"move"})
            s += (s.empty() ? "" : " ") + w;
        return s;
    }();
    std::vector<const Mention*> movers;
    for (const auto& m : mentions) {
        if (m.mover) movers.push_back(&m);
    }
    size_t prev_end = std::max(vm.end, begin);
    std::vector<std::pair<std::string, std::string>> said_here;
    for (size_t k = 0; k < movers.size(); ++k) {
        const Mention& m = *movers[k];
        std::vector<std::string> sides;
        if (m.part == "arm" || m.part == "leg") {
            if (m.side == "both" || (m.side.empty() && (m.plural || (verb && verb->symmetric)))) {
                sides = {"left", "right"};
            } else {
                sides = {m.side.empty() ? lex_.default_side : m.side};
            }
        } else {
            sides = {""};
        }
        const size_t next = k + 1 < movers.size() ? movers[k + 1]->begin : end;
        const std::string middle = m.begin > prev_end ? Words(t, prev_end, m.begin) : "";
        const std::string tail = Words(t, m.end, next);
        prev_end = m.end;
        for (const auto& side : sides) {
            const std::string part = side.empty() ? m.part : side + "_" + m.part;
            if (negated) {
                Add(part, 3, kDoNothing);
                continue;
            }
            std::string said = "the " + (side.empty() ? "" : side + " ") + m.word;
            said_here.emplace_back(part, said);
            Add(part, 2, Join({vtext, middle, said, tail}));
            if (!np.empty() && contact_.empty()) {
                contact_ =
                    m.side == "both" || sides.size() == 2 ? "both " + m.word + "s" : side + " " + m.word;
                if (m.word == "foot" && sides.size() == 2) contact_ = "both feet";
            }
        }
    }
    if (!verb || negated) return;
    if (!movers.empty()) last_said_ = said_here;
    // "raises the left arm, then lowers it": the pronoun is the parts the previous clause moved.
    if (movers.empty() && !verb->whole_body && !last_said_.empty()) {
        for (size_t i = vm.end; i < end; ++i) {
            if (t[i].low != "it" && t[i].low != "them") continue;
            for (const auto& [part, said] : last_said_)
                Add(part, 2, Join({vtext, said, Words(t, i + 1, end)}));
            return;
        }
    }
    // A whole-body verb with a thing on a named limb ("balances a tray on his right hand") is that limb's.
    if (movers.empty() || (verb->whole_body && np.empty())) {
        // Manner words after a limb verb carry over ("waves goodbye" → "wave the right hand goodbye").
        std::string manner;
        if (!verb->whole_body && !verb->holds_object) {
            bool all = vm.end < end;
            for (size_t i = vm.end; i < end && all; ++i) all = lex_.manner_words.count(t[i].low) > 0;
            if (all) manner = Words(t, vm.end, end);
        }
        for (const auto& [part, text0] : verb->parts) {
            std::string text = text0;
            if (auto p = text.find("{object}"); p != std::string::npos)
                text.replace(p, 8, object_np_.empty() ? "it" : object_np_);
            if (auto p = text.find("{rest}"); p != std::string::npos)
                text.replace(p, 6, Words(t, vm.end, end));
            Add(part, verb->whole_body ? 1 : 2, Join({text, manner}));
            if (!np.empty() && contact_.empty() && part != "torso" && part != "head") {
                const bool arm = part.find("arm") != std::string::npos;
                contact_ = part.substr(0, part.find('_')) + " " + (arm ? verb->contact : std::string("foot"));
            }
        }
    }
}

ParsedPrompt Parse1::Run() {
    std::vector<Token> toks = Tokenize(prompt_);
    bool any_word = false;
    for (const auto& t : toks) any_word = any_word || !IsPunct(t.low);
    if (!any_word) throw InputError("", "", "empty prompt");

    // "he's", "she's", "they're": the pronoun and "is" / "are".
    for (size_t i = 0; i < toks.size(); ++i) {
        static const std::map<std::string, std::pair<std::string, std::string>> contractions = {
            {"he's", {"he", "is"}},       {"she's", {"she", "is"}},   {"it's", {"it", "is"}},
            {"they're", {"they", "are"}}, {"you're", {"you", "are"}}, {"we're", {"we", "are"}},
            {"i'm", {"i", "am"}}};
        const auto it = contractions.find(toks[i].low);
        if (it == contractions.end()) continue;
        Token a = toks[i], b = Synthetic(it->second.second);
        a.low = it->second.first;
        a.orig = a.orig.substr(0, it->second.first.size());
        a.end = a.begin + a.orig.size();
        toks[i] = a;
        toks.insert(toks.begin() + i + 1, b);
    }
    // "turns her face rightward", "glances leftwards": "to the right / left", as the sides are said.
    for (size_t i = 0; i < toks.size(); ++i) {
        const std::string& w = toks[i].low;
        const bool r = w == "rightward" || w == "rightwards", l = w == "leftward" || w == "leftwards";
        if (!r && !l) continue;
        toks[i] = Synthetic("to");
        toks.insert(toks.begin() + i + 1, {Synthetic("the"), Synthetic(r ? "right" : "left")});
    }
    // "on tiptoe(s)", "on her tiptoes": on the toes of both feet.
    for (size_t i = 1; i < toks.size(); ++i) {
        if (toks[i].low != "tiptoe" && toks[i].low != "tiptoes") continue;
        const bool on = toks[i - 1].low == "on";
        if (!on && !(i >= 2 && toks[i - 2].low == "on" && lex_.possessives.count(toks[i - 1].low))) continue;
        toks[i] = Synthetic("toes");
        if (on) toks.insert(toks.begin() + i, Synthetic("the"));
    }
    // "one hand on her hip, the other waving", "raises one arm and then the other": "the other" is the other
    // of the limb "one" named.
    {
        // In another clause only: "hops from one foot to the other" is one hop.
        std::string one;
        bool apart = false;
        for (size_t i = 0; i + 1 < toks.size(); ++i) {
            const auto pw = lex_.part_words.find(toks[i + 1].low);
            if (toks[i].low == "one" && pw != lex_.part_words.end() &&
                (pw->second.part == "arm" || pw->second.part == "leg")) {
                one = pw->second.singular;
                apart = false;
            }
            apart = apart || IsSeparator(toks, i);
            if (!one.empty() && apart && toks[i].low == "the" && toks[i + 1].low == "other" &&
                (i + 2 >= toks.size() || !lex_.part_words.count(toks[i + 2].low)))
                toks.insert(toks.begin() + i + 2, Synthetic(one));
        }
    }
    // "with his hands on his head(,) he looks up": a "with" phrase before the subject belongs to the
    // subject's clause — "he looks up with his hands on his head".
    if (!toks.empty() && toks[0].low == "with") {
        static const std::set<std::string> pronouns = {"he", "she", "they", "i", "you", "we", "someone"};
        for (size_t j = 1; j + 1 < toks.size(); ++j) {
            if (!pronouns.count(toks[j].low)) continue;
            if (!MatchVerb(toks, j + 1, toks.size()).verb && !lex_.auxiliaries.count(toks[j + 1].low)) break;
            size_t e = j + 1;
            while (e < toks.size() && !IsSeparator(toks, e)) ++e;
            std::vector<Token> front(toks.begin(), toks.begin() + j);
            while (!front.empty() && IsPunct(front.back().low)) front.pop_back();
            std::vector<Token> re(toks.begin() + j, toks.begin() + e);
            re.insert(re.end(), front.begin(), front.end());
            re.insert(re.end(), toks.begin() + e, toks.end());
            for (auto& x : re) x.begin = x.end = 0;  // no longer in the prompt's order
            toks = std::move(re);
            break;
        }
    }
    // "left and right arms" is "both arms".
    for (size_t i = 0; i + 2 < toks.size(); ++i) {
        if (toks[i + 1].low == "and" && ((toks[i].low == "left" && toks[i + 2].low == "right") ||
                                         (toks[i].low == "right" && toks[i + 2].low == "left"))) {
            toks[i].low = "both";
            toks[i].orig = OrigSpan(toks, i, i + 3);
            toks[i].end = toks[i + 2].end;
            toks.erase(toks.begin() + i + 1, toks.begin() + i + 3);
        }
    }

    // The subject is everything before the first verb (or adverb / auxiliary): a role or a generic person.
    size_t v = toks.size();
    for (size_t i = 0; i < toks.size(); ++i) {
        if (MatchVerb(toks, i, toks.size()).verb || lex_.auxiliaries.count(toks[i].low) ||
            lex_.negation_triggers.count(toks[i].low)) {
            v = i;
            break;
        }
    }
    // A word that may be a verb the lexicon lacks, after the subject's noun: third person, past or -ing,
    // lower-case (not "Sherlock Holmes"), not after an article, a preposition, a number, a colour or a comma
    // or a body part ("a running man", "in sports clothes", "two dancers", "with long braids and …", "arms
    // crossed"), and not one of the lexicon's part, side, clothing or appearance words.
    auto unknown_verb_form = [&](size_t i) {
        if (i == 0 || i >= toks.size() || toks[i].orig.empty() || toks[i - 1].low.empty()) return false;
        const std::string &w = toks[i].low, &prev = toks[i - 1].low;
        auto ends = [&](std::string_view suffix) { return EndsAfterStem(w, suffix, 2); };
        static const std::set<std::string> not_after = {"in",     "with", "of",      "on",    "at",    "from",
                                                        "by",     "for",  "and",     "two",   "three", "four",
                                                        "five",   "six",  "seven",   "eight", "nine",  "ten",
                                                        "twenty", "few",  "several", "many",  "some"};
        return (ends("s") || ends("ed") || ends("ing")) && !ends("ss") && !ends("us") && !ends("is") &&
               !std::isupper(static_cast<unsigned char>(toks[i].orig[0])) &&
               !lex_.appearance_markers.count(w) && !lex_.part_words.count(w) && !lex_.sides.count(w) &&
               !lex_.clothing.count(w) && !lex_.colors.count(w) && !lex_.determiners.count(w) &&
               !not_after.count(prev) && !IsPunct(prev) && !lex_.appearance_markers.count(prev) &&
               !lex_.colors.count(prev) && !lex_.determiners.count(prev) &&
               !lex_.part_words.count(prev) &&  // "hands clasped behind back": the part starts the motion
               !std::isdigit(static_cast<unsigned char>(prev[0]));
    };
    // What may follow such a verb: an article, a pronoun, a preposition or particle, a number, a clause
    // joint or the end.
    auto follows_verb = [&](size_t j) {
        static const std::set<std::string> words = {
            "a",         "an",        "the",   "this", "that",   "some",  "someone", "somebody",
            "something", "him",       "her",   "them", "it",     "me",    "us",      "everyone",
            "with",      "up",        "down",  "out",  "in",     "into",  "forward", "forwards",
            "backward",  "backwards", "back",  "away", "around", "along", "for",     "like",
            "and",       "then",      "while", "as",   "over",   "high",  "low",     "hard",
            "one",       "two",       "three", "four", "five",   "both",  "all",     "again"};
        if (j >= toks.size() || IsPunct(toks[j].low) || words.count(toks[j].low) ||
            lex_.location_prepositions.count(toks[j].low) || lex_.possessives.count(toks[j].low))
            return true;
        return std::isdigit(static_cast<unsigned char>(toks[j].low[0])) != 0;
    };
    // A verb the lexicon lacks still ends the subject when it takes the body as its object: a word in verb
    // form (third person, past, -ing; or first, an imperative) not after a determiner, followed by a
    // possessive or a particle and a possessive ("the man waits with his hands …", "a fan pumps her fist",
    // "wobbles on his right foot"). "a man with his dog" stays a subject (no verb form after "a").
    for (size_t i = 0; i < v && i < toks.size(); ++i) {
        const std::string& w = toks[i].low;
        const bool last = i + 1 == toks.size();  // only an unknown verb with no object can end the text
        auto poss = [&](size_t j) { return j < toks.size() && lex_.possessives.count(toks[j].low) > 0; };
        static const std::set<std::string> particles = {"with", "on", "onto", "off",  "up",  "out",
                                                        "at",   "to", "over", "down", "into"};
        auto owned = [&](size_t j) { return poss(j) || (j < toks.size() && toks[j].low == "both"); };
        // Adverbs may come between ("waits patiently with her arms by her sides").
        size_t k = i + 1;
        while (k + 1 < toks.size() &&
               ((toks[k].low.size() > 3 && toks[k].low.compare(toks[k].low.size() - 2, 2, "ly") == 0) ||
                lex_.still_words.count(toks[k].low)))
            ++k;
        // "a student yawns and stretches …": an unknown verb joined to a known one.
        const bool joined = !last && (toks[i + 1].low == "and" || toks[i + 1].low == "then") &&
                            i + 2 < toks.size() && MatchVerb(toks, i + 2, toks.size()).verb;
        // "cheers with arms raised": "with" and a bare body part.
        const bool with_part = !last && toks[k].low == "with" && k + 1 < toks.size() &&
                               lex_.part_words.count(toks[k + 1].low) &&
                               !lex_.part_words.at(toks[k + 1].low).needs_determiner;
        // "plops down into a squat", "falls into a crouch": into a posture.
        auto into = [&](size_t j) {
            return j < toks.size() && (toks[j].low == "into" || toks[j].low == "onto");
        };
        const bool into_pose =
            !last && (into(k) || ((toks[k].low == "down" || toks[k].low == "back") && into(k + 1)));
        // A first word before "with" and a bare part is a subject's noun ("guy with hands behind head …").
        const bool takes_body = owned(k) || (!last && particles.count(toks[k].low) && owned(k + 1)) ||
                                joined || (with_part && i > 0) || into_pose;
        auto ends = [&](std::string_view suffix) { return EndsAfterStem(w, suffix, 2); };
        const bool verb_form = i == 0 || ends("s") || ends("ed") || ends("ing");
        // An unknown verb with any object or complement ("a clown juggles three balls", "a man talking on a
        // phone", "the conductor gestures").
        const bool takes_object = unknown_verb_form(i) && follows_verb(k);
        if ((!takes_body || !verb_form) && !takes_object) continue;
        if (IsPunct(w) || lex_.part_words.count(w) || lex_.determiners.count(w) ||
            lex_.possessives.count(w) || particles.count(w) || lex_.sides.count(w) ||
            lex_.clothing.count(w) || lex_.colors.count(w) || ends("ss"))
            continue;
        if (i > 0 && (lex_.determiners.count(toks[i - 1].low) || lex_.possessives.count(toks[i - 1].low)))
            continue;
        v = i;
        break;
    }
    // "a woman with her hands behind her head", "woman, head down": with no verb before it, a "with"
    // phrase about the body or a part after a comma is the motion, not the subject's description.
    for (size_t i = 1; i < v; ++i) {
        size_t j = i + 1;
        if (toks[i].low == "with") {
            // "with her hands …", "with both hands …", "with hands …".
            if (j >= toks.size() ||
                !(lex_.possessives.count(toks[j].low) || toks[j].low == "both" ||
                  (lex_.part_words.count(toks[j].low) && !lex_.part_words.at(toks[j].low).needs_determiner)))
                continue;
        } else if (toks[i].low != ",") {
            continue;
        }
        while (j < toks.size() &&
               (lex_.possessives.count(toks[j].low) || lex_.sides.count(toks[j].low) || toks[j].low == "the"))
            ++j;
        if (j < toks.size() && lex_.part_words.count(toks[j].low) &&
            !lex_.part_words.at(toks[j].low).needs_determiner) {
            v = toks[i].low == "," ? i + 1 : i;
            break;
        }
    }
    // Comma-less text ("guy hands behind head staring up", "woman left hand on hip"): a bare body part
    // right after the subject's noun, saying where it is or how it is held, starts the motion.
    for (size_t i = 1; i + 1 < v; ++i) {
        size_t p = i;
        if (lex_.sides.count(toks[p].low) && p + 2 < toks.size()) ++p;
        const auto pw = lex_.part_words.find(toks[p].low);
        if (pw == lex_.part_words.end() || pw->second.needs_determiner) continue;
        const std::string& prev = toks[i - 1].low;
        if (IsPunct(prev) || IsDet(toks, i - 1) || lex_.possessives.count(prev) || lex_.sides.count(prev) ||
            lex_.part_words.count(prev) || prev == "with" || prev == "and" || prev == "in" || prev == "of")
            continue;
        static const std::set<std::string> held = {"up",      "down",    "out",   "crossed",  "folded",
                                                   "raised",  "clasped", "apart", "together", "wide",
                                                   "forward", "back",    "high",  "behind",   "overhead"};
        const std::string& next = toks[p + 1].low;
        const bool ed = next.size() > 4 && next.compare(next.size() - 2, 2, "ed") == 0;
        if (!held.count(next) && !lex_.location_prepositions.count(next) && !ed) continue;
        v = i;
        break;
    }
    // A prompt that opens with a body part ("hands on hips, looking …", "his arms folded, he …") has no
    // subject before it.
    {
        size_t i = 0;
        if (i < toks.size() && (lex_.possessives.count(toks[i].low) || toks[i].low == "the")) ++i;
        if (i < toks.size() && lex_.sides.count(toks[i].low)) ++i;
        if (i < toks.size() && i < v && lex_.part_words.count(toks[i].low)) v = 0;
    }
    std::string subject_low = Words(toks, 0, v);
    size_t generic_len = 0;
    for (const auto& g : lex_.generic_subjects) {
        const size_t n = std::count(g.begin(), g.end(), ' ') + 1;
        if (n <= v && n > generic_len && Words(toks, 0, n) == g) generic_len = n;
    }
    // No verb found yet ("a tennis player serves overhand"): the first word in verb form, a few words in.
    for (size_t i = 1; v == toks.size() && i < std::min<size_t>(toks.size(), 8); ++i)
        if (unknown_verb_form(i)) v = i;
    if (v == toks.size()) v = generic_len;  // no verb at all: keep the words as motion, drop only "a person"
    // "dressed as a zombie, she staggers": the look before a comma and a pronoun subject.
    size_t look_end = v;
    if (v >= generic_len + 3 && toks[v - 2].low == "," &&
        std::find(lex_.generic_subjects.begin(), lex_.generic_subjects.end(), toks[v - 1].low) !=
            lex_.generic_subjects.end())
        look_end = v - 2;
    if (generic_len < look_end) {
        std::string a = OrigSpan(toks, generic_len, look_end);
        if (!a.empty()) appearance_.push_back(a);
    }
    (void)subject_low;

    std::vector<Token> motion(toks.begin() + v, toks.end());
    RemoveAppearance(motion);

    ParsedPrompt out;
    out.prompt = std::string(prompt_);
    out.backend = "rules";
    {
        std::vector<std::string> w;
        for (size_t i = 0; i < motion.size(); ++i) {
            std::string word = motion[i].orig;
            for (auto& ch : word) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
            if (lex_.possessives.count(word)) word = "the";
            // Imperative or bare forms become third person after the new subject "a person".
            const bool clause_start = w.empty() || w.back() == "and" || w.back() == "then" || w.back() == ",";
            if (clause_start && lex_.HeadsOf(word) && MatchVerb(motion, i, motion.size()).verb &&
                MatchVerb(motion, i, motion.size()).verb->words[0] == word)
                word = ThirdPerson(word);
            w.push_back(word);
        }
        while (!w.empty() && IsPunct(w.back())) w.pop_back();
        while (!w.empty() && IsPunct(w.front())) w.erase(w.begin());
        out.text = Join({"a person", Join(w)});
    }

    RewriteWithObject(motion);
    // Clauses: split at separators and before negations; a verbless, partless piece ("up and down") goes
    // back to the clause before it.
    std::vector<std::pair<size_t, size_t>> clauses;
    size_t start = 0;
    auto flush = [&](size_t e) {
        if (e <= start) return;
        const VerbMatch vm = FindVerb(motion, start, e);
        const bool has_part = !FindMentions(motion, start, e, vm).empty();
        bool neg = false;
        for (size_t i = start; i < e; ++i)
            neg = neg || lex_.negation_triggers.count(motion[i].low) || lex_.keep_verbs.count(motion[i].low);
        // "… and ties his shoe": a word in verb form the lexicon lacks, with an object, is a clause of its
        // own.
        const std::string& w0 = motion[start].low;
        auto ends = [&](std::string_view suffix) { return EndsAfterStem(w0, suffix, 3); };
        const bool unknown_verb =
            (ends("s") || ends("ed") || ends("ing")) && !ends("ss") && start + 1 < e &&
            (IsDet(motion, start + 1) || lex_.possessives.count(motion[start + 1].low)) &&
            !IsDet(motion, start) && !lex_.part_words.count(w0);
        if (!vm.verb && !has_part && !neg && !clauses.empty() && !unknown_verb) {
            clauses.back().second = e;
        } else {
            clauses.push_back({start, e});
        }
    };
    for (size_t i = 0; i < motion.size(); ++i) {
        if (i > start && StartsNewClause(motion, start, i)) {
            flush(i);
            start = i;
        }
        // Comma-less part lists ("left arm forward right arm back", "right hand up left hand on hip"): a
        // side word and a part after what an earlier part of the clause does start another clause.
        // So does a bare part saying how it is held right after another part or how one is held
        // ("standing on one leg arms out", "hands on hips head down").
        if (i > start && i + 1 < motion.size() && lex_.part_words.count(motion[i].low) &&
            !lex_.part_words.at(motion[i].low).needs_determiner) {
            static const std::set<std::string> held = {
                "up",   "down",    "out",  "crossed", "folded", "raised",   "clasped", "apart", "together",
                "wide", "forward", "back", "high",    "behind", "overhead", "bowed",   "low"};
            auto ed = [](const std::string& x) {
                return x.size() > 4 && x.compare(x.size() - 2, 2, "ed") == 0;
            };
            const std::string& prev = motion[i - 1].low;
            const std::string& next = motion[i + 1].low;
            // After another part, or after a verb and how it is done ("leaning forward hands on knees").
            bool part_before = false;
            for (size_t j = start; j < i && !part_before; ++j)
                part_before = lex_.part_words.count(motion[j].low) > 0;
            part_before = part_before || (FindVerb(motion, start, i).verb && held.count(prev));
            // Or right after a whole-body verb, which takes no part as its object ("man sitting hands on
            // knees").
            const VerbMatch pv = MatchVerb(motion, i - 1, motion.size());
            const bool after_posture = pv.verb && pv.verb->whole_body && pv.end == i;
            if (((part_before && (lex_.part_words.count(prev) || held.count(prev) || ed(prev)) && !pv.verb) ||
                 after_posture) &&
                (held.count(next) || lex_.location_prepositions.count(next) || next == "in" || ed(next))) {
                flush(i);
                start = i;
            }
        }
        if (i > start + 1 && (motion[i].low == "left" || motion[i].low == "right") && i + 1 < motion.size() &&
            lex_.part_words.count(motion[i + 1].low)) {
            static const std::set<std::string> joins = {"and", "with", "to", "of",
                                                        "in",  "both", "or", "then"};
            const std::string& prev = motion[i - 1].low;
            bool part_before = false;
            for (size_t j = start; j + 1 < i && !part_before; ++j)
                part_before = lex_.part_words.count(motion[j].low) > 0;
            if (part_before && !IsPunct(prev) && !IsDet(motion, i - 1) && !lex_.possessives.count(prev) &&
                !lex_.location_prepositions.count(prev) && !lex_.sides.count(prev) && !joins.count(prev) &&
                !MatchVerb(motion, i - 1, motion.size()).verb) {
                flush(i);
                start = i;
            }
        }
        // A purpose clause is an action of its own ("bends down to touch his toes", "kneels to pull weeds"):
        // "to" and a verb in base form start a clause at the verb.
        if (i > start && motion[i].low == "to" && i + 1 < motion.size()) {
            const VerbMatch pm = MatchVerb(motion, i + 1, motion.size());
            if (pm.verb && motion[i + 1].low == pm.verb->words[0] && FindVerb(motion, start, i).verb) {
                flush(i);
                start = i + 1;
                continue;
            }
        }
        if (IsSeparator(motion, i)) {
            flush(i);
            start = i + 1;
        } else if ((lex_.negation_triggers.count(motion[i].low) || lex_.keep_verbs.count(motion[i].low)) &&
                   i > start) {
            flush(i);
            start = i;
        }
    }
    flush(motion.size());
    for (const auto& [b, e] : clauses) Clause(motion, b, e);

    for (int p = 0; p < kNumParts; ++p) {
        out.part_texts[p] = slots_[p].texts.empty() ? kDoNothing : Join({slots_[p].texts.front()});
        for (size_t k = 1; k < slots_[p].texts.size(); ++k) out.part_texts[p] += " and " + slots_[p].texts[k];
    }
    for (const auto& a : appearance_) out.appearance += (out.appearance.empty() ? "" : ", ") + a;
    out.object = object_;
    if (!object_.empty()) out.contact_part = contact_.empty() ? lex_.default_side + " hand" : contact_;
    return out;
}

}  // namespace

ParsedPrompt RuleParser::Parse(std::string_view prompt) const { return Parse1(lex_, prompt).Run(); }

RuleAnalysis RuleParser::Analyze(std::string_view prompt) const {
    RuleAnalysis a;
    a.parsed = Parse1(lex_, prompt, &a.clauses).Run();
    return a;
}

}  // namespace gh::parse
