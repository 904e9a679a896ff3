// A small HTTP/1.1 client over POSIX sockets, enough for an OpenAI-compatible chat endpoint on the local
// network: http:// only, one request per connection, Content-Length / chunked / close-delimited bodies.
// Every step (name lookup aside, see PostJson) runs under one deadline, so no call can hang.
#pragma once

#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "io/error.h"

namespace gh::parse {

// A network or protocol failure; what() is one line without the URL (callers add it).
class HttpError : public Error {
  public:
    HttpError(const std::string& message, bool timed_out = false) : Error(message), timed_out_(timed_out) {}
    bool timed_out() const { return timed_out_; }

  private:
    bool timed_out_;
};

struct Url {
    std::string host;  // without brackets for IPv6 literals
    std::string port = "80";
    std::string path = "/";
};

// Throws HttpError for https:// ("https not supported; use a local proxy"), other schemes and bad syntax.
Url ParseUrl(const std::string& url);

struct HttpResponse {
    int status = 0;
    std::string reason;
    std::vector<std::pair<std::string, std::string>> headers;  // names lower-cased
    std::string body;                                          // de-chunked
    std::string Header(const std::string& lower_name) const;
};

// POSTs `body` and returns the whole response. `timeout_s` bounds connect, send and the complete read
// together. Host names are resolved with getaddrinfo first (numeric hosts never block). Responses over
// 16 MiB are refused. Throws HttpError.
HttpResponse HttpPost(const std::string& url, const std::vector<std::pair<std::string, std::string>>& headers,
                      std::string_view body, double timeout_s);

// Decodes a chunked body. Returns false while more bytes are needed; throws HttpError on bad framing.
bool DecodeChunked(std::string_view raw, std::string* out);

}  // namespace gh::parse
