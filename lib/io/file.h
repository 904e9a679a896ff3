// Whole-file reads and atomic whole-file writes; "-" means stdin / stdout.
#pragma once

#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

namespace gh::io {

// Reads a whole file (or stdin for "-") into memory. Throws InputError naming the path on failure.
std::string ReadFileBytes(const std::string& path);

// Writes bytes to `path` atomically (a TempFile, flushed, then renamed over the target), so a failure never
// leaves a partial file. "-" writes to stdout. Throws Error naming the path.
void WriteFileAtomic(const std::string& path, std::string_view bytes);

// The one temp-file-then-rename in the project: a new file beside `path` (same folder, so the rename is
// atomic) that Commit() flushes and renames over the target. Destroyed uncommitted, it is removed. `suffix`
// ends the temporary name, for writers that pick the format by extension (OpenCV: ".mp4").
class TempFile {
  public:
    explicit TempFile(std::string path, const std::string& suffix = "");
    ~TempFile();
    TempFile(const TempFile&) = delete;
    TempFile& operator=(const TempFile&) = delete;

    const std::string& path() const { return path_; }
    const std::string& temp_path() const { return temp_; }
    // Appends bytes through the open descriptor.
    void Write(std::string_view bytes);
    // fsync, mode 0644, rename over path(). Throws Error naming path() and leaves nothing behind on failure.
    void Commit();

  private:
    std::string path_;
    std::string temp_;
    int fd_ = -1;
    bool committed_ = false;
};

// Collects output for one target and commits it atomically; destroying it uncommitted writes nothing.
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

// Several files published into one folder together or not at all (gsrender's views, animate's frames,
// sdsrefine's snapshots). Files are written into a private stage; Publish() renames the stage into place when
// the folder is new, and otherwise moves each file in, first moving any file it replaces aside; if any step
// fails every move is undone, so the folder is left exactly as it was. Destroying an unpublished stage
// removes it and any parent folders it created. Not safe against a crash part-way through Publish() into an
// existing folder (the moves are separate renames); a new folder is published by one rename.
class StagedFolder {
  public:
    explicit StagedFolder(const std::string& folder);
    ~StagedFolder();
    StagedFolder(const StagedFolder&) = delete;
    StagedFolder& operator=(const StagedFolder&) = delete;

    // The path to write `name` at (a plain file name: no folders, not "." or "..").
    std::string File(const std::string& name) const;
    // Throws Error naming the file that could not be published; the folder is then unchanged.
    void Publish();

  private:
    std::string folder_;  // as given, for messages
    std::filesystem::path target_, stage_;
    bool target_exists_ = false;
    bool published_ = false;
    std::vector<std::filesystem::path> created_;  // parent folders made for a new target, outermost first
    void RemoveCreatedParents();
};

namespace testing {
// Makes the next StagedFolder::Publish into an existing folder fail after `moves` successful renames, to test
// the roll-back (negative: off). Test-only.
void FailPublishAfter(int moves);
}  // namespace testing

// True when the path names stdin/stdout.
inline bool IsStdStream(std::string_view path) { return path == "-"; }

}  // namespace gh::io
