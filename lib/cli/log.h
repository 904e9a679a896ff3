// Logging, progress and the version string: the part of lib/cli that library modules may use. No CLI11 here;
// only tools include cli/tool.h. Everything goes to stderr, tool name first ("smpl2gs: wrote out.ply").
#pragma once

#include <cstdint>
#include <memory>
#include <string>

namespace gh::cli {

enum class Verbosity { kQuiet = 0, kNormal = 1, kVerbose = 2 };

// Process-wide log settings, set by Tool::Run (tests may set them directly).
void SetLogContext(const std::string& tool_name, Verbosity verbosity);
Verbosity GetVerbosity();

// "tool: message" on stderr. Info is silenced by -q; Verbose needs -v; Warn always prints.
void Info(const std::string& message);
void Verbose(const std::string& message);
void Warn(const std::string& message);

// Progress of long work on stderr: a bar with rate and ETA on a terminal, otherwise a line every few seconds.
// Silent under -q. Thread-safe Advance().
class Progress {
  public:
    Progress(std::string label, int64_t total, std::string unit = "it");
    ~Progress();
    void Advance(int64_t n = 1);
    void Finish();
    // A short status shown after the counts on the next print (loss terms of an optimisation).
    void SetDetail(std::string detail);

  private:
    struct State;
    std::unique_ptr<State> state_;
};

// The version string printed by --version: "<tool> <project version>".
std::string VersionString(const std::string& tool_name);

}  // namespace gh::cli
