#include "parse/lexicon.h"

#include <nlohmann/json.hpp>
#include <sstream>

#include "io/data_path.h"
#include "io/error.h"
#include "io/file.h"
#include "parse/parts.h"

namespace gh::parse {
namespace {

using nlohmann::json;

bool EndsWith(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

bool IsVowel(char c) { return c == 'a' || c == 'e' || c == 'i' || c == 'o' || c == 'u'; }

std::vector<std::string> Words(const std::string& key) {
    std::vector<std::string> out;
    std::istringstream in(key);
    for (std::string w; in >> w;) out.push_back(w);
    return out;
}

// Reads a JSON array of strings at `field`; a missing optional field gives an empty list.
std::vector<std::string> StringList(const json& j, const std::string& field, const std::string& source,
                                    bool required = false) {
    std::vector<std::string> out;
    if (!j.contains(field)) {
        if (required) throw InputError(source, field, "is missing");
        return out;
    }
    const json& a = j.at(field);
    if (!a.is_array()) throw InputError(source, field, "must be an array of strings");
    for (const auto& v : a) {
        if (!v.is_string()) throw InputError(source, field, "must be an array of strings");
        out.push_back(v.get<std::string>());
    }
    return out;
}

std::set<std::string> StringSet(const json& j, const std::string& field, const std::string& source) {
    auto v = StringList(j, field, source);
    return {v.begin(), v.end()};
}

}  // namespace

std::string ThirdPerson(const std::string& h) {
    if (h.empty()) return h;
    if (EndsWith(h, "s") || EndsWith(h, "sh") || EndsWith(h, "ch") || EndsWith(h, "x") || EndsWith(h, "z") ||
        EndsWith(h, "o"))
        return h + "es";
    if (h.size() > 1 && h.back() == 'y' && !IsVowel(h[h.size() - 2]))
        return h.substr(0, h.size() - 1) + "ies";
    return h + "s";
}

std::vector<std::string> RegularForms(const std::string& h) {
    std::vector<std::string> f = {h, ThirdPerson(h)};
    if (h.size() > 2 && h.back() == 'e' && h[h.size() - 2] != 'e') {
        f.push_back(h.substr(0, h.size() - 1) + "ing");
        f.push_back(h + "d");
    } else if (h.size() > 1 && h.back() == 'y' && !IsVowel(h[h.size() - 2])) {
        f.push_back(h + "ing");
        f.push_back(h.substr(0, h.size() - 1) + "ied");
    } else {
        f.push_back(h + "ing");
        f.push_back(h + "ed");
    }
    return f;
}

const std::vector<std::string>* Lexicon::HeadsOf(const std::string& token) const {
    auto it = forms_to_heads.find(token);
    return it == forms_to_heads.end() ? nullptr : &it->second;
}

Lexicon ParseLexicon(const std::string& text, const std::string& source) {
    json j;
    try {
        j = json::parse(text);
    } catch (const json::parse_error& e) {
        throw InputError(source, "", std::string("is not valid JSON: ") + e.what());
    }
    if (!j.is_object()) throw InputError(source, "", "must hold a JSON object");
    Lexicon lex;
    lex.source = source;
    try {
        if (!j.contains("part_words") || !j["part_words"].is_object())
            throw InputError(source, "part_words", "is missing or not an object");
        for (const auto& [word, v] : j["part_words"].items()) {
            const std::string field = "part_words." + word;
            if (!v.is_object() || !v.contains("part") || !v["part"].is_string())
                throw InputError(source, field, "needs a string 'part'");
            PartWord pw;
            pw.part = v["part"].get<std::string>();
            if (pw.part != "head" && pw.part != "torso" && pw.part != "arm" && pw.part != "leg")
                throw InputError(source, field,
                                 "part must be head, torso, arm or leg, got '" + pw.part + "'");
            pw.unsided_part = v.value("unsided_part", std::string());
            pw.plural = v.contains("plural_of");
            pw.singular = v.value("plural_of", word);
            pw.needs_determiner = v.value("needs_determiner", false);
            lex.part_words[word] = pw;
        }
        if (!j.contains("sides") || !j["sides"].is_object()) throw InputError(source, "sides", "is missing");
        for (const auto& [word, v] : j["sides"].items()) {
            const std::string side = v.get<std::string>();
            if (side != "left" && side != "right" && side != "both")
                throw InputError(source, "sides." + word, "must be left, right or both");
            lex.sides[word] = side;
        }
        lex.determiners = StringSet(j, "determiners", source);
        lex.possessives = StringSet(j, "possessives", source);
        lex.location_prepositions = StringSet(j, "location_prepositions", source);
        lex.default_side = j.value("default_side", std::string("right"));
        lex.generic_subjects = StringList(j, "generic_subjects", source);
        lex.auxiliaries = StringSet(j, "auxiliaries", source);
        if (j.contains("appearance")) {
            const json& a = j["appearance"];
            lex.appearance_markers = StringSet(a, "markers", source);
            lex.clothing = StringSet(a, "clothing", source);
            lex.colors = StringSet(a, "colors", source);
        }
        if (j.contains("negation")) {
            const json& n = j["negation"];
            lex.negation_triggers = StringSet(n, "triggers", source);
            lex.keep_verbs = StringSet(n, "keep_verbs", source);
            lex.still_words = StringSet(n, "still_words", source);
        }
        lex.clause_separators = StringSet(j, "clause_separators", source);
        lex.objects = StringSet(j, "objects", source);
        lex.manner_words = StringSet(j, "manner_words", source);

        std::map<std::string, std::vector<std::string>> irregular;
        if (j.contains("irregular_forms")) {
            for (const auto& [head, v] : j["irregular_forms"].items())
                irregular[head] = StringList(j["irregular_forms"], head, source);
        }
        if (!j.contains("verbs") || !j["verbs"].is_object()) throw InputError(source, "verbs", "is missing");
        for (const auto& [key, v] : j["verbs"].items()) {
            const std::string field = "verbs." + key;
            VerbEntry e;
            e.key = key;
            e.words = Words(key);
            if (e.words.empty()) throw InputError(source, field, "empty verb key");
            e.whole_body = v.value("whole_body", false);
            e.symmetric = v.value("symmetric", false);
            e.holds_object = v.value("holds_object", false);
            e.acts_on_parts = v.value("acts_on_parts", false);
            e.contact = v.value("contact", std::string("hand"));
            if (v.contains("parts")) {
                for (const auto& [part, t] : v["parts"].items()) {
                    if (PartIndex(part) < 0)
                        throw InputError(source, field + ".parts." + part, "unknown part");
                    e.parts[part] = t.get<std::string>();
                }
            }
            const std::string& head = e.words.front();
            auto forms = RegularForms(head);
            if (auto it = irregular.find(head); it != irregular.end()) {
                forms = it->second;
                forms.push_back(head);
            }
            for (const auto& f : forms) {
                auto& heads = lex.forms_to_heads[f];
                if (std::find(heads.begin(), heads.end(), head) == heads.end()) heads.push_back(head);
            }
            lex.verbs[key] = std::move(e);
        }
    } catch (const nlohmann::json::exception& e) {
        throw InputError(source, "", std::string("wrong type: ") + e.what());
    }
    return lex;
}

Lexicon LoadLexicon(const std::string& path) { return ParseLexicon(io::ReadFileBytes(path), path); }

std::string ResolveLexiconPath(const std::string& explicit_path) {
    return io::ResolveDataPath(explicit_path, {.what = "lexicon",
                                               .env_var = "GH_PARTPARSE_LEXICON",
                                               .relative = "parse/lexicon.json",
                                               .probe = "",
                                               .hint = "set $GH_PARTPARSE_LEXICON or $GH_DATA_DIR"});
}

}  // namespace gh::parse
