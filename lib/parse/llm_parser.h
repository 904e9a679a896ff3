// The LLM backend of partparse: an OpenAI-compatible chat-completions endpoint asked for JSON that matches
// the six-part schema (seed 000 stage 1), validated, retried a bounded number of times.
#pragma once

#include <functional>
#include <string>
#include <string_view>

#include "io/error.h"
#include "parse/parts.h"

namespace gh::parse {

struct LlmOptions {
    std::string url;    // http://HOST:PORT (→ /v1/chat/completions) or a full …/chat/completions URL
    std::string model;  // "model" in the request
    std::string api_key_env;  // environment variable holding a bearer token; empty = no Authorization
    double timeout_s = 30;    // one request, connect to last byte
    int retries = 2;          // extra attempts after an invalid answer or a 5xx / 429 status
    int max_tokens = 512;
    std::string prompt_path;  // system prompt template; empty = parse/llm_prompt.txt in the data folder
    // Extra check of a schema-valid answer (partparse: every part text must match the action inventory);
    // a non-empty reason makes the answer invalid (retried, then LlmError). Empty = none.
    std::function<std::string(const ParsedPrompt&)> check;
};

// The URL the request goes to: `url` as given when it already ends with /chat/completions, otherwise
// `url` + "/v1/chat/completions" (a trailing "/" or "/v1" is not doubled).
std::string ChatCompletionsUrl(const std::string& url);

// The JSON schema the answer must match (sent as response_format.schema and substituted for {{SCHEMA}}).
std::string AnswerSchemaJson();

// Checks an answer's content (a JSON object, optionally in a ``` fence). On success fills `out` (text,
// appearance, part texts, object, contact) and returns ""; otherwise returns the reason.
std::string ValidateAnswer(const std::string& content, ParsedPrompt* out);

// Failure of the LLM backend; what() is "URL: reason".
class LlmError : public Error {
  public:
    using Error::Error;
};

class LlmParser {
  public:
    // Reads the prompt template now, so a missing file fails before any request.
    explicit LlmParser(LlmOptions options);
    // Throws LlmError after the last failed attempt.
    ParsedPrompt Parse(std::string_view prompt) const;

  private:
    LlmOptions options_;
    std::string endpoint_;
    std::string system_prompt_;
    std::string example_user_, example_assistant_;  // optional few-shot turn from the template
};

}  // namespace gh::parse
