#include "io/file.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <iterator>
#include <random>

#include "io/error.h"

namespace gh::io {
namespace {

std::string ParentDir(const std::string& path) {
    std::filesystem::path p(path);
    std::filesystem::path parent = p.parent_path();
    return parent.empty() ? std::string(".") : parent.string();
}

void WriteAll(int fd, std::string_view bytes, const std::string& path) {
    size_t done = 0;
    while (done < bytes.size()) {
        ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            throw Error(path + ": write failed: " + std::strerror(errno));
        }
        done += static_cast<size_t>(n);
    }
}

}  // namespace

std::string ReadFileBytes(const std::string& path) {
    if (IsStdStream(path)) {
        std::string data((std::istreambuf_iterator<char>(std::cin)), std::istreambuf_iterator<char>());
        if (std::cin.bad()) throw InputError("-", "", "cannot read stdin");
        return data;
    }
    std::error_code ec;
    if (std::filesystem::is_directory(path, ec)) throw InputError(path, "", "is a directory, expected a file");
    std::FILE* f = std::fopen(path.c_str(), "rb");
    if (!f) throw InputError(path, "", std::string("cannot open: ") + std::strerror(errno));
    std::string data;
    char chunk[1 << 16];
    size_t n;
    while ((n = std::fread(chunk, 1, sizeof(chunk), f)) > 0) data.append(chunk, n);
    bool failed = std::ferror(f);
    std::fclose(f);
    if (failed) throw InputError(path, "", "read error");
    return data;
}

void WriteFileAtomic(const std::string& path, std::string_view bytes) {
    if (IsStdStream(path)) {
        std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
        std::cout.flush();
        if (!std::cout) throw Error("-: cannot write to stdout");
        return;
    }
    std::string dir = ParentDir(path);
    std::string tmpl = dir + "/." + std::filesystem::path(path).filename().string() + ".tmpXXXXXX";
    std::string tmp = tmpl;
    int fd = ::mkstemp(tmp.data());
    if (fd < 0) throw Error(path + ": cannot write: " + std::strerror(errno));
    try {
        WriteAll(fd, bytes, path);
        if (::fsync(fd) != 0 && errno != EINVAL) throw Error(path + ": fsync failed: " + std::strerror(errno));
    } catch (...) {
        ::close(fd);
        ::unlink(tmp.c_str());
        throw;
    }
    ::fchmod(fd, 0644);
    ::close(fd);
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        int err = errno;
        ::unlink(tmp.c_str());
        throw Error(path + ": cannot write: " + std::strerror(err));
    }
}

AtomicFile::AtomicFile(std::string path) : path_(std::move(path)) {}

AtomicFile::~AtomicFile() = default;

void AtomicFile::CheckWritable() const {
    if (IsStdStream(path_)) return;
    std::error_code ec;
    if (std::filesystem::is_directory(path_, ec)) throw Error(path_ + ": is a directory, expected a file name");
    std::string dir = ParentDir(path_);
    if (!std::filesystem::is_directory(dir, ec)) throw Error(path_ + ": cannot write: folder '" + dir + "' does not exist");
    if (::access(dir.c_str(), W_OK) != 0) throw Error(path_ + ": cannot write: folder '" + dir + "' is not writable");
}

void AtomicFile::Commit() {
    if (committed_) return;
    WriteFileAtomic(path_, buffer_);
    committed_ = true;
}

}  // namespace gh::io
