// Whole-file reads and atomic whole-file writes; "-" means stdin / stdout.
#pragma once

#include <string>
#include <string_view>

namespace gh::io {

// Reads a whole file (or stdin for "-") into memory. Throws InputError naming the path on failure.
std::string ReadFileBytes(const std::string& path);

// Writes bytes to `path` atomically: a temporary file in the target folder, flushed, then renamed over the
// target, so a failure never leaves a partial file. "-" writes to stdout. Throws Error naming the path.
void WriteFileAtomic(const std::string& path, std::string_view bytes);

// Collects output for one target and commits it atomically; destroying it uncommitted writes nothing.
// For writers that produce several files and must publish all or none, commit them at the very end.
class AtomicFile {
  public:
    explicit AtomicFile(std::string path);
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    // Checks early (before long work) that the target folder exists and is writable; throws Error if not.
    void CheckWritable() const;
    std::string& buffer() { return buffer_; }
    void Commit();
    const std::string& path() const { return path_; }

  private:
    std::string path_;
    std::string buffer_;
    bool committed_ = false;
};

// True when the path names stdin/stdout.
inline bool IsStdStream(std::string_view path) { return path == "-"; }

}  // namespace gh::io
