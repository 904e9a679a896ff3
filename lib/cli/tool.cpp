#include "cli/tool.h"

#include <tbb/global_control.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <new>
#include <thread>

#include "cli/version.h"
#include "io/error.h"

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

Tool::Tool(std::string name, std::string description, bool stochastic)
    : name_(std::move(name)), app_(std::make_unique<CLI::App>(std::move(description), name_)) {
    app_->set_version_flag("--version", VersionString(name_));
    app_->add_flag("-q,--quiet", quiet_, "Print only errors and warnings");
    app_->add_flag("-v,--verbose", verbose_, "Print the resolved options and more detail");
    app_->add_option("--threads", common_.threads, "Worker threads (0 = every core)")
        ->check(CLI::Range(0, 4096))
        ->capture_default_str();
    if (stochastic) {
        app_->add_option("--seed", common_.seed, "Random seed; results are reproducible per seed and thread count")
            ->capture_default_str();
    }
    app_->get_formatter()->column_width(34);
}

Tool::~Tool() = default;

int Tool::Run(int argc, char** argv, const std::function<void()>& body) {
    SetLogContext(name_, Verbosity::kNormal);
    try {
        app_->parse(argc, argv);
    } catch (const CLI::CallForHelp&) {
        std::cout << app_->help();
        return 0;
    } catch (const CLI::CallForAllHelp&) {
        std::cout << app_->help("", CLI::AppFormatMode::All);
        return 0;
    } catch (const CLI::CallForVersion& e) {
        std::cout << e.what() << std::endl;
        return 0;
    } catch (const CLI::ParseError& e) {
        // CLI11's own codes are >= 100; every usage problem is exit 2 here.
        std::cerr << name_ << ": " << e.what() << " (see " << name_ << " --help)" << std::endl;
        return 2;
    }
    common_.verbosity = quiet_ ? Verbosity::kQuiet : (verbose_ > 0 ? Verbosity::kVerbose : Verbosity::kNormal);
    SetLogContext(name_, common_.verbosity);
    if (common_.verbosity == Verbosity::kVerbose) {
        Verbose("options:\n" + app_->config_to_str(true, false));
    }
    try {
        std::unique_ptr<tbb::global_control> limit;
        if (common_.threads > 0) {
            limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                          static_cast<size_t>(common_.threads));
        }
        body();
        return 0;
    } catch (const UsageError& e) {
        std::cerr << name_ << ": " << e.what() << " (see " << name_ << " --help)" << std::endl;
        return 2;
    } catch (const Error& e) {
        std::cerr << name_ << ": " << e.what() << std::endl;
        return 1;
    } catch (const std::bad_alloc&) {
        std::cerr << name_ << ": out of memory" << std::endl;
        return 1;
    } catch (const std::exception& e) {
        std::cerr << name_ << ": internal error: " << e.what() << std::endl;
        return 1;
    }
}

struct Progress::State {
    std::string label;
    std::string unit;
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
        std::snprintf(tail, sizeof(tail), " %3d%% %lld/%lld %.1f %s/s elapsed %s eta %s", static_cast<int>(frac * 100),
                      static_cast<long long>(d), static_cast<long long>(total), rate, unit.c_str(),
                      FormatDuration(elapsed).c_str(), final_line ? "00:00" : FormatDuration(eta).c_str());
        std::lock_guard<std::mutex> lock(g_log_mutex);
        if (tty) {
            const int width = 28;
            int filled = static_cast<int>(frac * width);
            std::string bar(static_cast<size_t>(filled), '#');
            bar.append(static_cast<size_t>(width - filled), '.');
            std::cerr << "\r" << g_tool << ": " << label << " [" << bar << "]" << tail << (final_line ? "\n" : "")
                      << std::flush;
        } else {
            std::cerr << g_tool << ": " << label << tail << "\n" << std::flush;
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

void Progress::Finish() {
    if (g_verbosity == Verbosity::kQuiet || state_->finished) return;
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->finished = true;
    state_->Print(true);
}

}  // namespace gh::cli
