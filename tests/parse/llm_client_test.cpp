// The HTTP client and the LLM backend against a scripted HTTP server on a loopback thread: framing
// (Content-Length, chunked, close), timeouts, refused connections, error statuses, invalid answers and
// retries.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdlib>
#include <deque>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>

#include "parse/http_client.h"
#include "parse/llm_parser.h"

namespace gh::parse {
namespace {

using nlohmann::json;

// One scripted reply per connection: raw bytes to send; kSilent: read the request and never answer (the
// connection stays open until the server is destroyed, and later connections are still served); kTrickle:
// headers promising a long body, then one byte every 50 ms until the server is destroyed (every read is
// quick, so only a deadline on the whole request can end it).
const std::string kSilent = "<silent>";
const std::string kTrickle = "<trickle>";

class ScriptServer {
  public:
    explicit ScriptServer(std::deque<std::string> replies) : replies_(std::move(replies)) {
        fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        a.sin_port = 0;
        EXPECT_EQ(::bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
        EXPECT_EQ(::listen(fd_, 8), 0);
        socklen_t len = sizeof(a);
        ::getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
        port_ = ntohs(a.sin_port);
        thread_ = std::thread([this] { Loop(); });
    }
    ~ScriptServer() {
        stop_ = true;
        thread_.join();
        for (int c : silent_) ::close(c);
        ::close(fd_);
    }
    std::string url() const { return "http://127.0.0.1:" + std::to_string(port_); }
    std::vector<std::string> requests() {
        std::lock_guard<std::mutex> l(mu_);
        return requests_;
    }

  private:
    void Loop() {
        while (!stop_) {
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, 50) <= 0) continue;
            const int c = ::accept(fd_, nullptr, nullptr);
            if (c < 0) continue;
            std::string req = ReadRequest(c);
            std::string reply;
            {
                std::lock_guard<std::mutex> l(mu_);
                requests_.push_back(req);
                reply = replies_.empty() ? "HTTP/1.1 503 Out Of Script\r\nContent-Length: 0\r\n\r\n"
                                         : replies_.front();
                if (!replies_.empty()) replies_.pop_front();
            }
            if (reply == kSilent) {
                silent_.push_back(c);
                continue;
            }
            if (reply == kTrickle) {
                const std::string head = "HTTP/1.1 200 OK\r\nContent-Length: 1000000\r\n\r\n";
                ::send(c, head.data(), head.size(), MSG_NOSIGNAL);
                while (!stop_ && ::send(c, "x", 1, MSG_NOSIGNAL) == 1) {
                    std::this_thread::sleep_for(std::chrono::milliseconds(50));
                }
            } else {
                ::send(c, reply.data(), reply.size(), MSG_NOSIGNAL);
            }
            ::close(c);
        }
    }
    // Reads headers and a Content-Length body (bounded by a short poll so a broken client cannot stall us).
    std::string ReadRequest(int c) {
        std::string req;
        char buf[4096];
        for (;;) {
            pollfd p{c, POLLIN, 0};
            if (::poll(&p, 1, 2000) <= 0) break;
            const ssize_t n = ::recv(c, buf, sizeof(buf), 0);
            if (n <= 0) break;
            req.append(buf, static_cast<size_t>(n));
            const size_t end = req.find("\r\n\r\n");
            if (end == std::string::npos) continue;
            const size_t cl = req.find("Content-Length: ");
            const size_t want = cl == std::string::npos ? 0 : std::stoul(req.substr(cl + 16));
            if (req.size() >= end + 4 + want) break;
        }
        return req;
    }

    int fd_ = -1;
    int port_ = 0;
    std::atomic<bool> stop_{false};
    std::thread thread_;
    std::mutex mu_;
    std::deque<std::string> replies_;
    std::vector<std::string> requests_;
    std::vector<int> silent_;  // connections held open unanswered (server thread only)
};

std::string Reply(int status, const std::string& body, const std::string& reason = "OK") {
    return "HTTP/1.1 " + std::to_string(status) + " " + reason + "\r\nContent-Type: application/json\r\n" +
           "Content-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
}

json GoodAnswer() {
    return {{"text", "a person kicks with the left leg"},
            {"appearance", "Iron Man"},
            {"head", "do nothing"},
            {"left_arm", "do nothing"},
            {"right_arm", "do nothing"},
            {"torso", "do nothing"},
            {"left_leg", "kick with the left leg"},
            {"right_leg", "do nothing"},
            {"object", ""},
            {"contact_part", ""}};
}

std::string Completion(const std::string& content) {
    json j = {{"id", "x"},
              {"object", "chat.completion"},
              {"choices",
               json::array({{{"index", 0}, {"message", {{"role", "assistant"}, {"content", content}}}}})}};
    return Reply(200, j.dump());
}

LlmOptions Options(const std::string& url, int retries = 2) {
    LlmOptions o;
    o.url = url;
    o.model = "test-model";
    o.timeout_s = 5;
    o.retries = retries;
    o.prompt_path = std::string(GH_DATA_DIR) + "/parse/llm_prompt.txt";
    return o;
}

std::string Body(const std::string& request) { return request.substr(request.find("\r\n\r\n") + 4); }

TEST(PartparseUrl, ParsesAndRejects) {
    Url u = ParseUrl("http://127.0.0.1:8080/v1/chat/completions");
    EXPECT_EQ(u.host, "127.0.0.1");
    EXPECT_EQ(u.port, "8080");
    EXPECT_EQ(u.path, "/v1/chat/completions");
    u = ParseUrl("http://localhost");
    EXPECT_EQ(u.port, "80");
    EXPECT_EQ(u.path, "/");
    u = ParseUrl("http://[::1]:9/x");
    EXPECT_EQ(u.host, "::1");
    EXPECT_EQ(u.port, "9");
    try {
        ParseUrl("https://api.example.com");
        FAIL();
    } catch (const HttpError& e) {
        EXPECT_STREQ(e.what(), "https not supported; use a local proxy");
    }
    EXPECT_THROW(ParseUrl("ftp://x"), HttpError);
    EXPECT_THROW(ParseUrl("http://:80"), HttpError);
    EXPECT_THROW(ParseUrl("http://h:99999"), HttpError);
    EXPECT_THROW(ParseUrl("http://h:abc"), HttpError);
}

TEST(PartparseUrl, ChatCompletionsEndpoint) {
    EXPECT_EQ(ChatCompletionsUrl("http://h:1"), "http://h:1/v1/chat/completions");
    EXPECT_EQ(ChatCompletionsUrl("http://h:1/"), "http://h:1/v1/chat/completions");
    EXPECT_EQ(ChatCompletionsUrl("http://h:1/v1"), "http://h:1/v1/chat/completions");
    EXPECT_EQ(ChatCompletionsUrl("http://h:1/api/chat/completions"), "http://h:1/api/chat/completions");
}

TEST(PartparseChunked, Decodes) {
    std::string out;
    EXPECT_TRUE(DecodeChunked("4\r\nWiki\r\n5;ext=1\r\npedia\r\n0\r\n\r\n", &out));
    EXPECT_EQ(out, "Wikipedia");
    EXPECT_FALSE(DecodeChunked("4\r\nWiki\r\n", &out));
    EXPECT_FALSE(DecodeChunked("4\r\nWi", &out));
    EXPECT_TRUE(DecodeChunked("0\r\nX-Trailer: 1\r\n\r\n", &out));
    EXPECT_EQ(out, "");
    EXPECT_THROW(DecodeChunked("zz\r\nab\r\n", &out), HttpError);
    EXPECT_THROW(DecodeChunked("2\r\nabc\r\n", &out), HttpError);
}

TEST(PartparseHttp, ContentLengthChunkedAndClose) {
    ScriptServer s({Reply(200, "{\"a\":1}"),
                    "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\n3\r\nabc\r\n2\r\nde\r\n0\r\n\r\n",
                    "HTTP/1.0 201 Created\r\nX: y\r\n\r\nuntil close"});
    HttpResponse r = HttpPost(s.url() + "/p", {{"X-Test", "1"}}, "{}", 5);
    EXPECT_EQ(r.status, 200);
    EXPECT_EQ(r.body, "{\"a\":1}");
    EXPECT_EQ(r.Header("content-type"), "application/json");
    r = HttpPost(s.url(), {}, "{}", 5);
    EXPECT_EQ(r.body, "abcde");
    r = HttpPost(s.url(), {}, "{}", 5);
    EXPECT_EQ(r.status, 201);
    EXPECT_EQ(r.reason, "Created");
    EXPECT_EQ(r.body, "until close");
    const auto reqs = s.requests();
    ASSERT_EQ(reqs.size(), 3u);
    EXPECT_EQ(reqs[0].rfind("POST /p HTTP/1.1\r\n", 0), 0u);
    EXPECT_NE(reqs[0].find("X-Test: 1\r\n"), std::string::npos);
    EXPECT_NE(reqs[0].find("Content-Length: 2\r\n"), std::string::npos);
}

TEST(PartparseHttp, MalformedResponses) {
    ScriptServer s({"garbage\r\n\r\n", "", "HTTP/1.1 200 OK\r\nContent-Length: 10\r\n\r\nshort",
                    "HTTP/1.1 200 OK\r\nTransfer-Encoding: chunked\r\n\r\nxyz\r\n"});
    EXPECT_THROW(HttpPost(s.url(), {}, "{}", 5), HttpError);
    try {
        HttpPost(s.url(), {}, "{}", 5);
        FAIL();
    } catch (const HttpError& e) {
        EXPECT_NE(std::string(e.what()).find("without answering"), std::string::npos) << e.what();
    }
    EXPECT_THROW(HttpPost(s.url(), {}, "{}", 5), HttpError);
    EXPECT_THROW(HttpPost(s.url(), {}, "{}", 5), HttpError);
}

TEST(PartparseHttp, SilentServerTimesOut) {
    ScriptServer s({kSilent});
    const auto t0 = std::chrono::steady_clock::now();
    try {
        HttpPost(s.url(), {}, "{}", 0.3);
        FAIL();
    } catch (const HttpError& e) {
        EXPECT_TRUE(e.timed_out());
        EXPECT_NE(std::string(e.what()).find("timed out"), std::string::npos);
    }
    // Not a speed assertion: only that the deadline, not the server, ended the call.
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(20));
}

// The timeout bounds the whole request, not each read: a body trickling in forever, a byte every 50 ms, still
// ends at the deadline (a bound, with a generous margin, not a speed).
TEST(PartparseHttp, TricklingServerHitsTheDeadline) {
    ScriptServer s({kTrickle});
    const auto t0 = std::chrono::steady_clock::now();
    try {
        HttpPost(s.url(), {}, "{}", 0.5);
        FAIL();
    } catch (const HttpError& e) {
        EXPECT_TRUE(e.timed_out()) << e.what();
        EXPECT_NE(std::string(e.what()).find("timed out"), std::string::npos) << e.what();
    }
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
}

TEST(PartparseHttp, ConnectionRefused) {
    // A port that was just free: bind, read the port, close.
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
    socklen_t len = sizeof(a);
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    const int port = ntohs(a.sin_port);
    ::close(fd);
    try {
        HttpPost("http://127.0.0.1:" + std::to_string(port), {}, "{}", 2);
        FAIL();
    } catch (const HttpError& e) {
        EXPECT_STREQ(e.what(), "connection refused");
    }
}

TEST(PartparseValidate, AcceptsAndRejects) {
    ParsedPrompt p;
    EXPECT_EQ(ValidateAnswer(GoodAnswer().dump(), &p), "");
    EXPECT_EQ(p.part_texts[4], "kick with the left leg");
    EXPECT_EQ(p.appearance, "Iron Man");
    EXPECT_EQ(p.backend, "llm");
    EXPECT_EQ(ValidateAnswer("```json\n" + GoodAnswer().dump() + "\n```", &p), "");
    EXPECT_NE(ValidateAnswer("not json", &p).find("not JSON"), std::string::npos);
    EXPECT_NE(ValidateAnswer("[1,2]", &p).find("not a JSON object"), std::string::npos);
    json j = GoodAnswer();
    j.erase("torso");
    EXPECT_EQ(ValidateAnswer(j.dump(), &p), "answer lacks key 'torso'");
    j = GoodAnswer();
    j["head"] = 3;
    EXPECT_EQ(ValidateAnswer(j.dump(), &p), "key 'head' is not a string");
    j = GoodAnswer();
    j["left_arm"] = "  ";
    EXPECT_EQ(ValidateAnswer(j.dump(), &p), "key 'left_arm' is empty");
    j = GoodAnswer();
    j["right_leg"] = std::string(201, 'a');
    EXPECT_EQ(ValidateAnswer(j.dump(), &p), "key 'right_leg' is longer than 200 characters");
    j = GoodAnswer();
    j["right_leg"] = std::string(200, 'a');
    EXPECT_EQ(ValidateAnswer(j.dump(), &p), "");
    j = GoodAnswer();
    j["object"] = "axe";
    j["contact_part"] = "right hand";
    EXPECT_EQ(ValidateAnswer(j.dump(), &p), "");
    EXPECT_EQ(p.object, "axe");
    EXPECT_EQ(p.contact_part, "right hand");
}

TEST(PartparseLlm, ValidAnswerAndRequestShape) {
    ScriptServer s({Completion(GoodAnswer().dump())});
    setenv("GH_TEST_LLM_KEY", "sekret", 1);
    LlmOptions o = Options(s.url());
    o.api_key_env = "GH_TEST_LLM_KEY";
    ParsedPrompt p = LlmParser(o).Parse("Iron Man kicks with his left leg");
    EXPECT_EQ(p.text, "a person kicks with the left leg");
    EXPECT_EQ(p.prompt, "Iron Man kicks with his left leg");
    const auto reqs = s.requests();
    ASSERT_EQ(reqs.size(), 1u);
    EXPECT_EQ(reqs[0].rfind("POST /v1/chat/completions HTTP/1.1", 0), 0u);
    EXPECT_NE(reqs[0].find("Authorization: Bearer sekret\r\n"), std::string::npos);
    const json req = json::parse(Body(reqs[0]));
    EXPECT_EQ(req["model"], "test-model");
    EXPECT_EQ(req["response_format"]["type"], "json_object");
    EXPECT_EQ(req["response_format"]["schema"]["required"].size(), 10u);
    // system, the template's worked example (user + assistant), then the prompt.
    ASSERT_EQ(req["messages"].size(), 4u);
    EXPECT_EQ(req["messages"][3]["content"], "Iron Man kicks with his left leg");
    EXPECT_EQ(req["messages"][2]["role"], "assistant");
    EXPECT_NO_THROW(json::parse(req["messages"][2]["content"].get<std::string>()));
    EXPECT_NE(req["messages"][0]["content"].get<std::string>().find("\"left_arm\""), std::string::npos);
    EXPECT_EQ(req["messages"][0]["content"].get<std::string>().find("=== example"), std::string::npos);
}

TEST(PartparseLlm, MissingApiKeyVariable) {
    LlmOptions o = Options("http://127.0.0.1:9");
    o.api_key_env = "GH_TEST_SURELY_UNSET_VAR";
    unsetenv("GH_TEST_SURELY_UNSET_VAR");
    EXPECT_THROW(LlmParser(o).Parse("x"), LlmError);
}

TEST(PartparseLlm, RetriesInvalidAnswersThenSucceeds) {
    json missing = GoodAnswer();
    missing.erase("head");
    ScriptServer s(
        {Completion("this is not json"), Completion(missing.dump()), Completion(GoodAnswer().dump())});
    ParsedPrompt p = LlmParser(Options(s.url(), 2)).Parse("kick");
    EXPECT_EQ(p.part_texts[4], "kick with the left leg");
    const auto reqs = s.requests();
    ASSERT_EQ(reqs.size(), 3u);
    // The retry tells the model what was wrong.
    const json third = json::parse(Body(reqs[2]));
    EXPECT_NE(third["messages"].back()["content"].get<std::string>().find("lacks key 'head'"),
              std::string::npos);
}

TEST(PartparseLlm, GivesUpAfterRetries) {
    ScriptServer s({Completion("{}"), Completion("{}")});
    try {
        LlmParser(Options(s.url(), 1)).Parse("kick");
        FAIL();
    } catch (const LlmError& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.rfind(s.url() + "/v1/chat/completions: ", 0), 0u) << m;
        EXPECT_NE(m.find("after 2 attempts"), std::string::npos) << m;
    }
    EXPECT_EQ(s.requests().size(), 2u);
}

TEST(PartparseLlm, ServerErrorIsRetriedUnauthorizedIsNot) {
    ScriptServer s({Reply(500, "boom", "Internal Server Error"), Completion(GoodAnswer().dump())});
    EXPECT_EQ(LlmParser(Options(s.url())).Parse("kick").part_texts[4], "kick with the left leg");
    ScriptServer u({Reply(401, "{\"error\":\"bad key\"}", "Unauthorized"), Completion(GoodAnswer().dump())});
    try {
        LlmParser(Options(u.url())).Parse("kick");
        FAIL();
    } catch (const LlmError& e) {
        EXPECT_NE(std::string(e.what()).find("HTTP 401 Unauthorized"), std::string::npos) << e.what();
    }
    EXPECT_EQ(u.requests().size(), 1u);
}

TEST(PartparseLlm, NotACompletion) {
    ScriptServer s({Reply(200, "{\"choices\": []}"), Reply(200, "<html>")});
    try {
        LlmParser(Options(s.url(), 1)).Parse("kick");
        FAIL();
    } catch (const LlmError& e) {
        EXPECT_NE(std::string(e.what()).find("not a chat completion"), std::string::npos) << e.what();
    }
}

// A server that never answers costs one timeout: not retried (each retry would cost another), the error names
// the endpoint and the timeout, and the call ends within the bound plus a generous margin.
TEST(PartparseLlm, SilentServerIsNotRetried) {
    ScriptServer s({kSilent, Completion(GoodAnswer().dump())});
    LlmOptions o = Options(s.url(), 2);
    o.timeout_s = 1;
    const auto t0 = std::chrono::steady_clock::now();
    try {
        LlmParser(o).Parse("kick");
        FAIL();
    } catch (const LlmError& e) {
        const std::string m = e.what();
        EXPECT_EQ(m.rfind(s.url() + "/v1/chat/completions: ", 0), 0u) << m;
        EXPECT_NE(m.find("timed out"), std::string::npos) << m;
    }
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(10));
    EXPECT_EQ(s.requests().size(), 1u);
}

TEST(PartparseLlm, HttpsRejectedUpFront) {
    EXPECT_THROW(LlmParser(Options("https://example.com")), HttpError);
}

}  // namespace
}  // namespace gh::parse
