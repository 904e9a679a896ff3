// The rule parser's word lists (data/parse/lexicon.json; the format is in docs/tools/partparse.md).
#pragma once

#include <map>
#include <set>
#include <string>
#include <vector>

namespace gh::parse {

struct PartWord {
    std::string part;          // head, torso, arm or leg (arm / leg take a side)
    std::string unsided_part;  // used when no side word precedes it ("hip" → leg, "the hip" → torso)
    std::string singular;      // "hands" → "hand"; the word itself when singular
    bool plural = false;
    bool needs_determiner = false;  // "back", "body", "face": parts only after "the/his/left…"
};

struct VerbEntry {
    std::string key;                           // "walk", "bend over", "stand on one leg"
    std::vector<std::string> words;            // key split on spaces
    bool whole_body = false;                   // defaults apply even when the clause names parts
    bool symmetric = false;                    // an unsided singular part means both sides
    bool holds_object = false;                 // the noun phrase after it is a held object
    bool acts_on_parts = false;                // parts after it are touched, not moved ("scratch the head")
    std::string contact = "hand";              // what touches an object this verb acts on
    std::map<std::string, std::string> parts;  // default part texts (part name → text)
};

struct Lexicon {
    std::string source;                          // the file it came from, for messages
    std::map<std::string, PartWord> part_words;  // may hold two-word keys ("upper body")
    std::map<std::string, std::string> sides;    // "left" → left, "both" → both, "either" → right
    std::set<std::string> determiners, possessives, location_prepositions;
    std::string default_side = "right";
    std::vector<std::string> generic_subjects;
    std::set<std::string> auxiliaries;
    std::set<std::string> appearance_markers, clothing, colors;
    std::set<std::string> negation_triggers, keep_verbs, still_words;
    std::set<std::string> clause_separators;
    std::set<std::string> objects;
    std::set<std::string> manner_words;
    std::map<std::string, VerbEntry> verbs;
    std::map<std::string, std::vector<std::string>> forms_to_heads;  // "ran" → {"run"}

    // Lemma heads a token may be a form of (empty when it is no verb form).
    const std::vector<std::string>* HeadsOf(const std::string& token) const;
};

// The regular inflections of a verb head: base, third person, -ing, -ed (irregular ones come from the file).
std::vector<std::string> RegularForms(const std::string& head);
// "raise" → "raises", "touch" → "touches", "carry" → "carries".
std::string ThirdPerson(const std::string& head);

// Parses lexicon JSON text. Throws InputError(source, json path, reason) on a bad file.
Lexicon ParseLexicon(const std::string& json_text, const std::string& source);
Lexicon LoadLexicon(const std::string& path);
// The explicit path, else $GH_PARTPARSE_LEXICON, else parse/lexicon.json in the data folder
// (io::ResolveDataPath). Throws InputError when none exists.
std::string ResolveLexiconPath(const std::string& explicit_path);

}  // namespace gh::parse
