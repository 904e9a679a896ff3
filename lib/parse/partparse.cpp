#include "parse/partparse.h"

#include <cctype>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "cli/log.h"
#include "io/error.h"
#include "io/file.h"
#include "io/npz.h"
#include "net/http.h"
#include "parse/lexicon.h"
#include "parse/meaning_parser.h"
#include "parse/rule_parser.h"
#include "text/minilm.h"

namespace gh::parse {
namespace {

bool EndsWith(const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

std::string Trim(std::string s) {
    const char* ws = " \t\r\n";
    s.erase(0, s.find_first_not_of(ws));
    s.erase(s.find_last_not_of(ws) + 1);
    return s;
}

// NPZ (UCS-4) and JSON both need well-formed UTF-8; say which prompt is broken instead of failing at write
// time.
bool ValidUtf8(const std::string& s) {
    for (size_t i = 0; i < s.size();) {
        const auto c = static_cast<unsigned char>(s[i]);
        const size_t n = c < 0x80 ? 1 : (c >> 5) == 0x6 ? 2 : (c >> 4) == 0xE ? 3 : (c >> 3) == 0x1E ? 4 : 0;
        if (n == 0 || i + n > s.size()) return false;
        for (size_t k = 1; k < n; ++k) {
            if ((static_cast<unsigned char>(s[i + k]) >> 6) != 0x2) return false;
        }
        i += n;
    }
    return true;
}

bool HasObject(const std::vector<ParsedPrompt>& records) {
    for (const auto& r : records) {
        if (!r.object.empty()) return true;
    }
    return false;
}

nlohmann::json RecordJson(const ParsedPrompt& r) {
    nlohmann::json j;
    j["prompt"] = r.prompt;
    j["text"] = r.text;
    j["appearance"] = r.appearance;
    j["part_names"] = std::vector<std::string>(kPartNames.begin(), kPartNames.end());
    j["part_texts"] = std::vector<std::string>(r.part_texts.begin(), r.part_texts.end());
    if (!r.object.empty()) {
        j["object"] = r.object;
        j["contact_part"] = r.contact_part;
    }
    j["parser"] = r.backend;
    return j;
}

}  // namespace

void PartparseOptions::Check() const {
    const bool from_words = !words.empty();
    if (from_words && !text_file.empty())
        throw UsageError("give the prompt as TEXT or --text-file, not both");
    if (!from_words && text_file.empty())
        throw UsageError("no prompt: give TEXT, --text-file FILE or - for stdin");
    if (words.size() > 1) {
        for (const auto& w : words) {
            if (w == "-") throw UsageError("'-' (stdin) cannot be combined with TEXT words");
        }
    }
    if (output.empty()) throw UsageError("--output is empty");
    if (!use_llm && !llm.model.empty()) throw UsageError("--model needs --llm URL");
    if (use_llm && llm.model.empty()) throw UsageError("--llm needs --model NAME");
    if (use_llm && llm.url.empty()) throw UsageError("--llm URL is empty");
    if (!use_llm && llm_fallback) throw UsageError("--llm-fallback needs --llm URL");
    if (!(llm.timeout_s > 0) || llm.timeout_s > 3600)
        throw UsageError("--timeout must be in (0, 3600] seconds");
    if (llm.retries < 0 || llm.retries > 10) throw UsageError("--retries must be in 0..10");
    if (parser != "meaning" && parser != "rules") throw UsageError("--parser must be meaning or rules");
    if (threshold >= 1) throw UsageError("--threshold must be below 1");
}

// A prompt of spaces and ASCII punctuation alone ("...", "#$%!") has nothing to parse.
bool HasWord(const std::string& text) {
    for (const char ch : text) {
        const auto u = static_cast<unsigned char>(ch);
        if (u >= 0x80 || std::isalnum(u)) return true;
    }
    return false;
}

std::string NoWords(const std::string& text) {
    const std::string t = Trim(text);
    return t.empty() ? "empty prompt" : "empty prompt ('" + t + "' has no words)";
}

std::vector<std::string> ReadPrompts(const PartparseOptions& o) {
    std::vector<std::string> prompts;
    const bool from_stream = !o.text_file.empty() || (o.words.size() == 1 && o.words[0] == "-");
    if (!from_stream) {
        std::string joined;
        for (const auto& w : o.words) joined += (joined.empty() ? "" : " ") + w;
        if (!HasWord(joined)) throw InputError("", "", NoWords(joined));
        if (!ValidUtf8(joined)) throw InputError("", "", "prompt is not valid UTF-8");
        return {Trim(joined)};
    }
    const std::string source = o.text_file.empty() ? "-" : o.text_file;
    std::istringstream in(io::ReadFileBytes(source));
    int line_no = 0;
    for (std::string line; std::getline(in, line);) {
        ++line_no;
        line = Trim(line);
        if (!ValidUtf8(line))
            throw InputError(source, "line " + std::to_string(line_no), "is not valid UTF-8");
        if (line.empty() || line[0] == '#') continue;
        if (!HasWord(line)) throw InputError(source, "line " + std::to_string(line_no), NoWords(line));
        prompts.push_back(line);
    }
    if (prompts.empty()) throw InputError(source == "-" ? "stdin" : source, "", "no prompt (empty input)");
    return prompts;
}

std::vector<ParsedPrompt> ParsePrompts(const PartparseOptions& o, const std::vector<std::string>& prompts) {
    const std::string lexicon = ResolveLexiconPath(o.lexicon_path);
    const RuleParser rules(LoadLexicon(lexicon));
    MeaningOptions mo;
    mo.actions_path = o.actions_path;
    mo.minilm_dir = o.minilm_dir;
    if (o.threshold >= 0) mo.threshold = o.threshold;
    mo.head_path = o.motion_head;
    // The meaning parser is the offline backend, and the LLM's answers are checked against its inventory. It
    // is built on first use (MiniLM and the inventory's embeddings take a second), so an LLM run that fails
    // on the network fails at once and one that needs no check or fallback never loads it.
    std::unique_ptr<MeaningParser> meaning;
    auto meaning_parser = [&]() -> const MeaningParser& {
        if (!meaning) meaning = std::make_unique<MeaningParser>(rules.lexicon(), mo);
        return *meaning;
    };
    std::unique_ptr<LlmParser> llm;
    const std::string* asked = nullptr;  // the prompt being asked (the check rejects echoes of it)
    if (o.use_llm) {
        LlmOptions lo = o.llm;
        if (o.llm_check) {
            lo.check = [&meaning_parser, &asked](const ParsedPrompt& p) {
                ParsedPrompt q = p;
                if (q.prompt.empty() && asked) q.prompt = *asked;
                return meaning_parser().CheckPartTexts(q);
            };
        }
        try {
            llm = std::make_unique<LlmParser>(lo);
        } catch (const net::HttpError& e) {
            throw LlmError(o.llm.url + ": " + e.what());
        }
    }
    if (!llm && o.parser == "meaning") return meaning_parser().ParseBatch(prompts);
    std::vector<ParsedPrompt> out;
    for (const auto& p : prompts) {
        if (llm) {
            try {
                asked = &p;
                out.push_back(llm->Parse(p));
                continue;
            } catch (const LlmError& e) {
                if (!o.llm_fallback) throw;
                cli::Warn(std::string("LLM failed (") + e.what() + "); using the " + o.parser + " parser");
            }
        }
        out.push_back(o.parser == "meaning" ? meaning_parser().Parse(p) : rules.Parse(p));
    }
    return out;
}

Embeddings EmbedRecords(const std::vector<ParsedPrompt>& records, const std::string& minilm_dir) {
    const text::MiniLmEncoder enc = text::MiniLmEncoder::Load(minilm_dir);
    std::vector<std::string> parts, texts;
    for (const auto& r : records) {
        parts.insert(parts.end(), r.part_texts.begin(), r.part_texts.end());
        texts.push_back(r.text);
    }
    auto flat = [](const Eigen::MatrixXf& m) {
        std::vector<float> v(static_cast<size_t>(m.size()));
        for (Eigen::Index i = 0; i < m.rows(); ++i) {
            for (Eigen::Index k = 0; k < m.cols(); ++k) v[static_cast<size_t>(i * m.cols() + k)] = m(i, k);
        }
        return v;
    };
    return {flat(enc.EncodeBatch(parts)), flat(enc.EncodeBatch(texts))};
}

std::string ToJson(const std::vector<ParsedPrompt>& records, bool batch, const Embeddings* emb) {
    constexpr size_t kDim = text::MiniLmEncoder::kDim;
    auto add_emb = [&](nlohmann::json& rec, size_t i) {
        if (!emb) return;
        nlohmann::json pe = nlohmann::json::array();
        for (size_t p = 0; p < kNumParts; ++p) {
            const float* row = emb->part_emb.data() + (i * kNumParts + p) * kDim;
            pe.push_back(std::vector<float>(row, row + kDim));
        }
        rec["part_emb"] = pe;
        const float* t = emb->text_emb.data() + i * kDim;
        rec["text_emb"] = std::vector<float>(t, t + kDim);
    };
    if (records.size() == 1 && !batch) {
        nlohmann::json rec = RecordJson(records[0]);
        add_emb(rec, 0);
        return rec.dump(2) + "\n";
    }
    nlohmann::json j;
    j["part_names"] = std::vector<std::string>(kPartNames.begin(), kPartNames.end());
    j["records"] = nlohmann::json::array();
    for (size_t i = 0; i < records.size(); ++i) {
        nlohmann::json rec = RecordJson(records[i]);
        rec.erase("part_names");
        add_emb(rec, i);
        j["records"].push_back(rec);
    }
    return j.dump(2) + "\n";
}

void WriteParts(const std::string& path, const std::vector<ParsedPrompt>& records, bool batch, bool json,
                const Embeddings* emb) {
    if (json) {
        io::WriteFileAtomic(path, ToJson(records, batch, emb));
        return;
    }
    io::Npz npz;
    const bool one = records.size() == 1 && !batch;
    const int64_t n = static_cast<int64_t>(records.size());
    auto column = [&](auto get) {
        std::vector<std::string> v;
        for (const auto& r : records) v.push_back(get(r));
        return one ? io::Array::FromString(v[0]) : io::Array::FromStrings({n}, v);
    };
    npz.Set("text", column([](const ParsedPrompt& r) { return r.text; }));
    npz.Set("appearance", column([](const ParsedPrompt& r) { return r.appearance; }));
    npz.Set("part_names", io::Array::FromStrings({kNumParts}, {kPartNames.begin(), kPartNames.end()}));
    std::vector<std::string> texts;
    for (const auto& r : records) texts.insert(texts.end(), r.part_texts.begin(), r.part_texts.end());
    npz.Set("part_texts",
            one ? io::Array::FromStrings({kNumParts}, texts) : io::Array::FromStrings({n, kNumParts}, texts));
    if (HasObject(records)) {
        npz.Set("object", column([](const ParsedPrompt& r) { return r.object; }));
        npz.Set("contact_part", column([](const ParsedPrompt& r) { return r.contact_part; }));
    }
    if (emb) {
        const int64_t d = text::MiniLmEncoder::kDim;
        npz.Set("part_emb", one ? io::Array::From<float>({kNumParts, d}, emb->part_emb)
                                : io::Array::From<float>({n, kNumParts, d}, emb->part_emb));
        npz.Set("text_emb", one ? io::Array::From<float>({d}, emb->text_emb)
                                : io::Array::From<float>({n, d}, emb->text_emb));
    }
    npz.Set("prompt", column([](const ParsedPrompt& r) { return r.prompt; }));
    npz.Set("parser", column([](const ParsedPrompt& r) { return r.backend; }));
    io::WriteNpz(path, npz);
}

void RunPartparse(const PartparseOptions& o) {
    o.Check();
    const bool json = o.json || (EndsWith(o.output, ".json") && !io::IsStdStream(o.output));
    if (!io::IsStdStream(o.output)) io::AtomicFile(o.output).CheckWritable();
    const std::vector<std::string> prompts = ReadPrompts(o);
    const std::vector<ParsedPrompt> records = ParsePrompts(o, prompts);
    for (const auto& r : records) {
        std::string line = "'" + r.prompt + "' -> '" + r.text + "' (" + r.backend + ")";
        for (int i = 0; i < kNumParts; ++i)
            line += std::string("\n  ") + kPartNames[i] + ": " + r.part_texts[i];
        cli::Verbose(line);
    }
    Embeddings emb;
    if (o.embed) emb = EmbedRecords(records, o.minilm_dir);
    WriteParts(o.output, records, o.batch, json, o.embed ? &emb : nullptr);
    if (!io::IsStdStream(o.output))
        cli::Info("wrote " + std::to_string(records.size()) + " prompt(s) to " + o.output);
}

}  // namespace gh::parse
