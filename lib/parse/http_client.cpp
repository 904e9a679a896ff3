#include "parse/http_client.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netdb.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

namespace gh::parse {
namespace {

constexpr size_t kMaxResponse = 16u << 20;
using Clock = std::chrono::steady_clock;

std::string Lower(std::string s) {
    for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
}

class Socket {
  public:
    explicit Socket(int fd) : fd_(fd) {}
    ~Socket() {
        if (fd_ >= 0) ::close(fd_);
    }
    Socket(const Socket&) = delete;
    Socket& operator=(const Socket&) = delete;
    int fd() const { return fd_; }
    int release() {
        int f = fd_;
        fd_ = -1;
        return f;
    }

  private:
    int fd_;
};

// Milliseconds left before the deadline; throws the timeout error once it has passed.
int Remaining(Clock::time_point deadline, const char* what) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) throw HttpError(std::string("timed out ") + what, true);
    return static_cast<int>(std::min<long long>(left, 1 << 30));
}

// Waits for `events` on fd; false on timeout.
void WaitFor(int fd, short events, Clock::time_point deadline, const char* what) {
    for (;;) {
        pollfd p{fd, events, 0};
        const int r = ::poll(&p, 1, Remaining(deadline, what));
        if (r > 0) return;
        if (r == 0) throw HttpError(std::string("timed out ") + what, true);
        if (errno != EINTR) throw HttpError(std::string("poll failed: ") + std::strerror(errno));
    }
}

int Connect(const Url& url, Clock::time_point deadline) {
    addrinfo hints{};
    hints.ai_family = AF_UNSPEC;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* res = nullptr;
    const int rc = ::getaddrinfo(url.host.c_str(), url.port.c_str(), &hints, &res);
    if (rc != 0) throw HttpError("cannot resolve host '" + url.host + "': " + ::gai_strerror(rc));
    std::string last_error = "no address";
    for (addrinfo* a = res; a; a = a->ai_next) {
        Socket s(::socket(a->ai_family, a->ai_socktype | SOCK_NONBLOCK | SOCK_CLOEXEC, a->ai_protocol));
        if (s.fd() < 0) {
            last_error = std::strerror(errno);
            continue;
        }
        if (::connect(s.fd(), a->ai_addr, a->ai_addrlen) != 0) {
            if (errno != EINPROGRESS) {
                last_error = errno == ECONNREFUSED ? "connection refused" : std::strerror(errno);
                continue;
            }
            try {
                WaitFor(s.fd(), POLLOUT, deadline, "connecting");
            } catch (...) {
                ::freeaddrinfo(res);
                throw;
            }
            int err = 0;
            socklen_t len = sizeof(err);
            ::getsockopt(s.fd(), SOL_SOCKET, SO_ERROR, &err, &len);
            if (err != 0) {
                last_error = err == ECONNREFUSED ? "connection refused" : std::strerror(err);
                continue;
            }
        }
        ::freeaddrinfo(res);
        return s.release();
    }
    ::freeaddrinfo(res);
    throw HttpError(last_error);
}

void SendAll(int fd, std::string_view data, Clock::time_point deadline) {
    size_t sent = 0;
    while (sent < data.size()) {
        const ssize_t n = ::send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
        if (n > 0) {
            sent += static_cast<size_t>(n);
        } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            WaitFor(fd, POLLOUT, deadline, "sending the request");
        } else if (n < 0 && errno == EINTR) {
            continue;
        } else {
            throw HttpError(std::string("send failed: ") + std::strerror(errno));
        }
    }
}

// Parses the status line and headers of `head` (without the blank line).
void ParseHead(std::string_view head, HttpResponse* r) {
    size_t eol = head.find("\r\n");
    const std::string status_line(head.substr(0, eol));
    // "HTTP/1.1 200 OK"
    if (status_line.rfind("HTTP/1.", 0) != 0 || status_line.size() < 12 || status_line[8] != ' ')
        throw HttpError("malformed status line '" + status_line.substr(0, 60) + "'");
    const std::string code = status_line.substr(9, 3);
    if (code.size() != 3 || !std::isdigit(static_cast<unsigned char>(code[0])) ||
        !std::isdigit(static_cast<unsigned char>(code[1])) ||
        !std::isdigit(static_cast<unsigned char>(code[2])))
        throw HttpError("malformed status line '" + status_line.substr(0, 60) + "'");
    r->status = std::stoi(code);
    r->reason = status_line.size() > 13 ? status_line.substr(13) : "";
    while (eol != std::string_view::npos) {
        const size_t start = eol + 2;
        eol = head.find("\r\n", start);
        std::string_view line = head.substr(start, eol == std::string_view::npos ? head.npos : eol - start);
        if (line.empty()) continue;
        const size_t colon = line.find(':');
        if (colon == std::string_view::npos) throw HttpError("malformed header line");
        std::string value(line.substr(colon + 1));
        while (!value.empty() && (value.front() == ' ' || value.front() == '\t')) value.erase(0, 1);
        while (!value.empty() && (value.back() == ' ' || value.back() == '\t')) value.pop_back();
        r->headers.emplace_back(Lower(std::string(line.substr(0, colon))), value);
    }
}

}  // namespace

std::string HttpResponse::Header(const std::string& lower_name) const {
    for (const auto& [k, v] : headers) {
        if (k == lower_name) return v;
    }
    return "";
}

Url ParseUrl(const std::string& text) {
    const std::string low = Lower(text);
    if (low.rfind("https://", 0) == 0) throw HttpError("https not supported; use a local proxy");
    if (low.rfind("http://", 0) != 0) throw HttpError("unsupported URL (expected http://HOST[:PORT][/PATH])");
    std::string rest = text.substr(7);
    Url url;
    const size_t slash = rest.find('/');
    std::string authority = rest.substr(0, slash);
    if (slash != std::string::npos) url.path = rest.substr(slash);
    if (authority.find('@') != std::string::npos) throw HttpError("credentials in the URL are not supported");
    if (!authority.empty() && authority.front() == '[') {
        const size_t close = authority.find(']');
        if (close == std::string::npos) throw HttpError("bad IPv6 literal in URL");
        url.host = authority.substr(1, close - 1);
        if (close + 1 < authority.size()) {
            if (authority[close + 1] != ':') throw HttpError("bad URL authority");
            url.port = authority.substr(close + 2);
        }
    } else {
        const size_t colon = authority.rfind(':');
        url.host = authority.substr(0, colon);
        if (colon != std::string::npos) url.port = authority.substr(colon + 1);
    }
    if (url.host.empty()) throw HttpError("URL has no host");
    if (url.port.empty() || url.port.size() > 5 ||
        url.port.find_first_not_of("0123456789") != std::string::npos || std::stoi(url.port) > 65535 ||
        std::stoi(url.port) == 0)
        throw HttpError("bad port '" + url.port + "' in URL");
    return url;
}

bool DecodeChunked(std::string_view raw, std::string* out) {
    out->clear();
    size_t pos = 0;
    for (;;) {
        const size_t eol = raw.find("\r\n", pos);
        if (eol == std::string_view::npos) return false;
        std::string_view size_line = raw.substr(pos, eol - pos);
        size_line = size_line.substr(0, size_line.find(';'));  // chunk extensions
        while (!size_line.empty() && size_line.back() == ' ') size_line.remove_suffix(1);
        if (size_line.empty() || size_line.size() > 8 ||
            size_line.find_first_not_of("0123456789abcdefABCDEF") != std::string_view::npos)
            throw HttpError("malformed chunk size");
        const size_t n = std::stoul(std::string(size_line), nullptr, 16);
        pos = eol + 2;
        if (n == 0) {
            // Trailers end with an empty line.
            for (;;) {
                const size_t e = raw.find("\r\n", pos);
                if (e == std::string_view::npos) return false;
                if (e == pos) return true;
                pos = e + 2;
            }
        }
        if (raw.size() < pos + n + 2) return false;
        if (raw.substr(pos + n, 2) != "\r\n") throw HttpError("malformed chunk terminator");
        out->append(raw.substr(pos, n));
        if (out->size() > kMaxResponse) throw HttpError("response too large");
        pos += n + 2;
    }
}

HttpResponse HttpPost(const std::string& url_text,
                      const std::vector<std::pair<std::string, std::string>>& headers, std::string_view body,
                      double timeout_s) {
    const Url url = ParseUrl(url_text);
    const auto deadline = Clock::now() + std::chrono::milliseconds(static_cast<long long>(timeout_s * 1000));
    Socket s(Connect(url, deadline));

    std::string host = url.host.find(':') != std::string::npos ? "[" + url.host + "]" : url.host;
    std::string req =
        "POST " + url.path + " HTTP/1.1\r\nHost: " + host + ":" + url.port +
        "\r\nContent-Type: application/json\r\nAccept: application/json\r\nConnection: close\r\n"
        "Content-Length: " +
        std::to_string(body.size()) + "\r\n";
    for (const auto& [k, v] : headers) req += k + ": " + v + "\r\n";
    req += "\r\n";
    SendAll(s.fd(), req, deadline);
    SendAll(s.fd(), body, deadline);

    std::string raw;
    HttpResponse r;
    size_t body_start = std::string::npos;
    long long content_length = -1;
    bool chunked = false;
    char buf[16384];
    for (;;) {
        if (body_start != std::string::npos) {
            std::string_view rest(raw);
            rest.remove_prefix(body_start);
            if (chunked && DecodeChunked(rest, &r.body)) return r;
            if (content_length >= 0 && static_cast<long long>(rest.size()) >= content_length) {
                r.body = std::string(rest.substr(0, static_cast<size_t>(content_length)));
                return r;
            }
        }
        WaitFor(s.fd(), POLLIN, deadline, "waiting for the response");
        const ssize_t n = ::recv(s.fd(), buf, sizeof(buf), 0);
        if (n < 0) {
            if (errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK) continue;
            throw HttpError(errno == ECONNRESET ? "connection reset by the server"
                                                : std::string("recv failed: ") + std::strerror(errno));
        }
        if (n == 0) {  // the server closed the connection
            if (body_start == std::string::npos)
                throw HttpError(raw.empty() ? "server closed the connection without answering"
                                            : "server closed the connection inside the response headers");
            if (chunked) throw HttpError("server closed the connection inside a chunked body");
            if (content_length >= 0) throw HttpError("response body shorter than its Content-Length");
            r.body = raw.substr(body_start);
            return r;
        }
        raw.append(buf, static_cast<size_t>(n));
        if (raw.size() > kMaxResponse) throw HttpError("response too large");
        if (body_start == std::string::npos) {
            const size_t end = raw.find("\r\n\r\n");
            if (end == std::string::npos) {
                if (raw.size() > 65536) throw HttpError("response headers too large");
                continue;
            }
            ParseHead(std::string_view(raw).substr(0, end), &r);
            body_start = end + 4;
            chunked = Lower(r.Header("transfer-encoding")).find("chunked") != std::string::npos;
            const std::string cl = r.Header("content-length");
            if (!chunked && !cl.empty()) {
                if (cl.find_first_not_of("0123456789") != std::string::npos || cl.size() > 12)
                    throw HttpError("malformed Content-Length '" + cl + "'");
                content_length = std::stoll(cl);
            }
        }
    }
}

}  // namespace gh::parse
