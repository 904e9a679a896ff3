#include "cli/log.h"

#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <mutex>

#include "cli/version.h"

namespace gh::cli {
namespace {

std::string g_tool = "gh";
Verbosity g_verbosity = Verbosity::kNormal;
std::mutex g_log_mutex;

void Emit(const std::string& message) {
    std::lock_guard<std::mutex> lock(g_log_mutex);
    std::cerr << g_tool << ": " << message << std::endl;
}

std::string FormatDuration(double seconds) {
    if (!std::isfinite(seconds) || seconds < 0) return "--:--";
    int s = static_cast<int>(seconds + 0.5);
    char buf[32];
    if (s >= 3600) {
        std::snprintf(buf, sizeof(buf), "%d:%02d:%02d", s / 3600, (s / 60) % 60, s % 60);
    } else {
        std::snprintf(buf, sizeof(buf), "%02d:%02d", s / 60, s % 60);
    }
    return buf;
}

}  // namespace

void SetLogContext(const std::string& tool_name, Verbosity verbosity) {
    g_tool = tool_name;
    g_verbosity = verbosity;
}

Verbosity GetVerbosity() { return g_verbosity; }

void Info(const std::string& message) {
    if (g_verbosity >= Verbosity::kNormal) Emit(message);
}

void Verbose(const std::string& message) {
    if (g_verbosity >= Verbosity::kVerbose) Emit(message);
}

void Warn(const std::string& message) { Emit("warning: " + message); }

std::string VersionString(const std::string& tool_name) { return tool_name + " " + kProjectVersion; }

struct Progress::State {
    std::string label;
    std::string unit;
    std::string detail;  // guarded by mutex
    int64_t total = 0;
    std::atomic<int64_t> done{0};
    bool tty = false;
    bool finished = false;
    std::chrono::steady_clock::time_point start;
    std::chrono::steady_clock::time_point last_print;
    std::mutex mutex;

    void Print(bool final_line) {
        using namespace std::chrono;
        auto now = steady_clock::now();
        double elapsed = duration<double>(now - start).count();
        int64_t d = done.load();
        double rate = elapsed > 0 ? d / elapsed : 0.0;
        double eta = rate > 0 ? (total - d) / rate : NAN;
        double frac = total > 0 ? static_cast<double>(d) / total : 1.0;
        char tail[160];
        std::snprintf(tail, sizeof(tail), " %3d%% %lld/%lld %.1f %s/s elapsed %s eta %s",
                      static_cast<int>(frac * 100), static_cast<long long>(d), static_cast<long long>(total),
                      rate, unit.c_str(), FormatDuration(elapsed).c_str(),
                      final_line ? "00:00" : FormatDuration(eta).c_str());
        const std::string extra = detail.empty() ? "" : " | " + detail;
        std::lock_guard<std::mutex> lock(g_log_mutex);
        if (tty) {
            const int width = 28;
            int filled = static_cast<int>(frac * width);
            std::string bar(static_cast<size_t>(filled), '#');
            bar.append(static_cast<size_t>(width - filled), '.');
            // \033[K clears what a longer previous line left behind.
            std::cerr << "\r" << g_tool << ": " << label << " [" << bar << "]" << tail << extra << "\033[K"
                      << (final_line ? "\n" : "") << std::flush;
        } else {
            std::cerr << g_tool << ": " << label << tail << extra << "\n" << std::flush;
        }
        last_print = now;
    }
};

Progress::Progress(std::string label, int64_t total, std::string unit) : state_(std::make_unique<State>()) {
    state_->label = std::move(label);
    state_->unit = std::move(unit);
    state_->total = total;
    state_->tty = ::isatty(STDERR_FILENO);
    state_->start = state_->last_print = std::chrono::steady_clock::now();
}

Progress::~Progress() = default;

void Progress::Advance(int64_t n) {
    if (g_verbosity == Verbosity::kQuiet) return;
    state_->done += n;
    auto now = std::chrono::steady_clock::now();
    const auto every = state_->tty ? std::chrono::milliseconds(100) : std::chrono::milliseconds(5000);
    std::unique_lock<std::mutex> lock(state_->mutex, std::try_to_lock);
    if (lock.owns_lock() && now - state_->last_print >= every) state_->Print(false);
}

void Progress::SetDetail(std::string detail) {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->detail = std::move(detail);
}

void Progress::Finish() {
    if (g_verbosity == Verbosity::kQuiet || state_->finished) return;
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->finished = true;
    state_->Print(true);
}

}  // namespace gh::cli
