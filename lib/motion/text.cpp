#include <cctype>
#include <set>
#include <sstream>
#include <vector>

#include "motion/readers.h"
#include "parse/lexicon.h"

namespace gh::motion {
namespace {

std::vector<std::string> Words(const std::string& s) {
    // Split on spaces, keeping ',' and '.' as their own tokens.
    std::vector<std::string> out;
    std::string cur;
    auto flush = [&] {
        if (!cur.empty()) out.push_back(cur);
        cur.clear();
    };
    for (unsigned char c : s) {
        if (std::isspace(c)) {
            flush();
        } else if (c == ',' || c == '.' || c == ';' || c == '!' || c == '?') {
            flush();
            out.push_back(std::string(1, c == ';' ? ',' : char(c)));
        } else {
            cur += static_cast<char>(std::tolower(c));
        }
    }
    flush();
    return out;
}

bool Is(const std::vector<std::string>& w, size_t i, std::initializer_list<const char*> seq) {
    size_t k = i;
    for (const char* s : seq) {
        if (k >= w.size() || w[k] != s) return false;
        ++k;
    }
    return true;
}

}  // namespace

std::string PreprocessCaption(const std::string& caption) {
    static const std::vector<std::vector<std::string>> subjects = {
        {"a", "person"},  {"the", "person"}, {"a", "man"},       {"the", "man"},       {"a", "woman"},
        {"the", "woman"}, {"someone"},       {"somebody"},       {"a", "human"},       {"the", "human"},
        {"a", "figure"},  {"the", "figure"}, {"a", "character"}, {"the", "character"}, {"a", "guy"},
        {"the", "guy"},   {"a", "boy"},      {"a", "girl"},      {"a", "player"},      {"an", "individual"},
        {"he"},           {"she"},           {"they"},           {"person"},           {"man"},
        {"woman"}};
    std::vector<std::string> w = Words(caption);
    std::vector<std::string> out;
    bool subject_done = false;
    for (size_t i = 0; i < w.size();) {
        // Temporal markers.
        if (Is(w, i, {"after", "that"})) {
            i += 2;
            continue;
        }
        if (Is(w, i, {"and", "then"})) {
            out.push_back("and");
            i += 2;
            continue;
        }
        if (w[i] == "then" || w[i] == "finally" || w[i] == "afterwards" || w[i] == "lastly" ||
            (w[i] == "first" &&
             (i == 0 || out.empty() || out.back() == "," || out.back() == "and" || out.back() == "person"))) {
            ++i;
            continue;
        }
        if ((w[i] == "starts" || w[i] == "begins" || w[i] == "started" || w[i] == "began") &&
            i + 2 < w.size() && w[i + 1] == "to") {
            out.push_back(parse::ThirdPerson(w[i + 2]));
            i += 3;
            continue;
        }
        if ((w[i] == "starts" || w[i] == "begins") && i + 1 < w.size() && w[i + 1].size() > 4 &&
            w[i + 1].compare(w[i + 1].size() - 3, 3, "ing") == 0) {
            ++i;  // "starts walking" → "walking"… keep the participle, drop the marker
            continue;
        }
        // The subject: the first one becomes "a person", later pronouns "the person".
        bool matched = false;
        if (out.empty() || out.back() == "," || out.back() == "and" || out.back() == "." ||
            out.back() == "while") {
            for (const auto& s : subjects) {
                size_t k = 0;
                while (k < s.size() && i + k < w.size() && w[i + k] == s[k]) ++k;
                if (k == s.size()) {
                    if (!subject_done) {
                        out.push_back("a");
                        out.push_back("person");
                        subject_done = true;
                    } else if (s.size() == 1 && (s[0] == "he" || s[0] == "she" || s[0] == "they")) {
                        out.push_back("the");
                        out.push_back("person");
                    } else {
                        out.insert(out.end(), s.begin(), s.end());
                    }
                    i += k;
                    matched = true;
                    break;
                }
            }
        }
        if (matched) continue;
        if ((w[i] == "his" || w[i] == "her" || w[i] == "their") && i + 1 < w.size() && w[i + 1] != "," &&
            w[i + 1] != ".") {
            out.push_back("the");
            ++i;
            continue;
        }
        if (!subject_done && !out.empty()) subject_done = true;  // the caption did not start with a subject
        out.push_back(w[i]);
        ++i;
    }
    // Tidy: no leading/trailing punctuation, no doubled commas, no "and ," or ", and and".
    std::string text;
    for (size_t i = 0; i < out.size(); ++i) {
        const std::string& t = out[i];
        if (t == "," || t == ".") {
            if (text.empty() || text.back() == ',' || text.back() == '.' || i + 1 == out.size()) continue;
            text += t;
            continue;
        }
        if (t == "and" && !text.empty() && text.size() >= 4 && text.compare(text.size() - 4, 4, " and") == 0)
            continue;
        if (!text.empty()) text += ' ';
        text += t;
    }
    while (!text.empty() && (text.back() == '.' || text.back() == ',' || text.back() == ' ')) text.pop_back();
    return text;
}

}  // namespace gh::motion
