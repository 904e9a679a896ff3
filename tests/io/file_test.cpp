#include "io/file.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "io/error.h"

namespace gh::io {
namespace {

namespace fs = std::filesystem;

TEST(File, AtomicWriteThenRead) {
    fs::path dir = fs::temp_directory_path() / "gh_file_test";
    fs::create_directories(dir);
    std::string path = (dir / "a.bin").string();
    WriteFileAtomic(path, std::string("hello\0world", 11));
    EXPECT_EQ(ReadFileBytes(path), std::string("hello\0world", 11));
    // No temporary left behind.
    int entries = 0;
    for (auto& e : fs::directory_iterator(dir)) entries += e.is_regular_file();
    EXPECT_EQ(entries, 1);
    fs::remove_all(dir);
}

TEST(File, MissingFolderFailsWithoutOutput) {
    EXPECT_THROW(WriteFileAtomic("/nonexistent_gh_dir/x.bin", "abc"), Error);
    AtomicFile f("/nonexistent_gh_dir/x.bin");
    EXPECT_THROW(f.CheckWritable(), Error);
}

TEST(File, UncommittedAtomicFileWritesNothing) {
    std::string path = (fs::temp_directory_path() / "gh_uncommitted.bin").string();
    fs::remove(path);
    {
        AtomicFile f(path);
        f.buffer() = "data";
    }
    EXPECT_FALSE(fs::exists(path));
}

TEST(File, MissingInputNamesThePath) {
    try {
        ReadFileBytes("/nonexistent_gh_dir/in.npz");
        FAIL();
    } catch (const InputError& e) {
        EXPECT_EQ(e.file(), "/nonexistent_gh_dir/in.npz");
        EXPECT_NE(std::string(e.what()).find("/nonexistent_gh_dir/in.npz: cannot open"), std::string::npos);
    }
}

}  // namespace
}  // namespace gh::io
