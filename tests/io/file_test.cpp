#include "io/file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>

#include "io/error.h"
#include "scratch.h"

namespace gh::io {
namespace {

namespace fs = std::filesystem;

TEST(File, AtomicWriteThenRead) {
    fs::path dir = gh::test::ScratchDir("io_file");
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
    const fs::path dir = gh::test::ScratchDir("io_file");
    const std::string path = (dir / "uncommitted.bin").string();
    {
        AtomicFile f(path);
        f.buffer() = "data";
    }
    EXPECT_FALSE(fs::exists(path));
    fs::remove_all(dir);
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

TEST(TempFile, UncommittedLeavesNothingAndSuffixIsKept) {
    const fs::path dir = gh::test::ScratchDir("io_tempfile");
    fs::remove_all(dir);
    fs::create_directories(dir);
    {
        TempFile t((dir / "v.mp4").string(), ".mp4");
        EXPECT_EQ(fs::path(t.temp_path()).extension(), ".mp4");
        EXPECT_EQ(fs::path(t.temp_path()).parent_path(), dir);
        t.Write("x");
    }
    EXPECT_TRUE(fs::is_empty(dir));
    {
        TempFile t((dir / "a.txt").string());
        t.Write("abc");
        t.Commit();
    }
    EXPECT_EQ(ReadFileBytes((dir / "a.txt").string()), "abc");
    EXPECT_EQ(fs::status(dir / "a.txt").permissions() & fs::perms::all, fs::perms(0644));
    fs::remove_all(dir);
}

// The folder's entries and their contents (hidden stage folders included, so a leftover shows).
std::map<std::string, std::string> Snapshot(const fs::path& dir) {
    std::map<std::string, std::string> out;
    for (const auto& e : fs::directory_iterator(dir)) {
        const std::string name = e.path().filename().string();
        out[name] = e.is_directory() ? "<dir>" : ReadFileBytes(e.path().string());
    }
    return out;
}

void Stage(StagedFolder& stage, const std::map<std::string, std::string>& files) {
    for (const auto& [name, bytes] : files) WriteFileAtomic(stage.File(name), bytes);
}

TEST(StagedFolder, NewFolderAppearsWholeWithItsParents) {
    const fs::path root = gh::test::ScratchDir("io_staged");
    fs::remove_all(root);
    fs::create_directories(root);
    {
        StagedFolder stage((root / "a/b/out").string());
        Stage(stage, {{"1.png", "one"}, {"cameras.json", "{}"}});
        EXPECT_FALSE(fs::exists(root / "a/b/out"));
        stage.Publish();
    }
    EXPECT_EQ(Snapshot(root / "a/b/out"),
              (std::map<std::string, std::string>{{"1.png", "one"}, {"cameras.json", "{}"}}));
    EXPECT_EQ(Snapshot(root / "a/b").size(), 1u);  // no stage left beside it
    {
        // Unpublished: nothing, and the parent folders it made are gone again.
        StagedFolder stage((root / "x/y/out").string());
        Stage(stage, {{"1.png", "one"}});
    }
    EXPECT_FALSE(fs::exists(root / "x"));
    fs::remove_all(root);
}

TEST(StagedFolder, ExistingFolderReplacesNamedFilesAndKeepsTheRest) {
    const fs::path dir = gh::test::ScratchDir("io_staged");
    fs::remove_all(dir);
    fs::create_directories(dir);
    WriteFileAtomic((dir / "keep.txt").string(), "mine");
    WriteFileAtomic((dir / "1.png").string(), "old");
    {
        StagedFolder stage(dir.string());
        Stage(stage, {{"1.png", "new"}, {"2.png", "two"}});
        stage.Publish();
    }
    EXPECT_EQ(Snapshot(dir),
              (std::map<std::string, std::string>{{"1.png", "new"}, {"2.png", "two"}, {"keep.txt", "mine"}}));
    fs::remove_all(dir);
}

// A failure part-way through publishing into an existing folder undoes every move: the folder is as it was.
TEST(StagedFolder, FailurePartWayLeavesTheFolderAsItWas) {
    const fs::path dir = gh::test::ScratchDir("io_staged");
    for (int fail_after = 0; fail_after < 5; ++fail_after) {
        fs::remove_all(dir);
        fs::create_directories(dir);
        WriteFileAtomic((dir / "keep.txt").string(), "mine");
        WriteFileAtomic((dir / "a.png").string(), "old a");
        WriteFileAtomic((dir / "c.png").string(), "old c");
        const auto before = Snapshot(dir);
        {
            StagedFolder stage(dir.string());
            Stage(stage, {{"a.png", "new a"}, {"b.png", "new b"}, {"c.png", "new c"}});
            // Five renames in all: a aside, a in, b in, c aside, c in.
            testing::FailPublishAfter(fail_after);
            try {
                stage.Publish();
                ADD_FAILURE() << "publish succeeded with a fault after " << fail_after << " moves";
            } catch (const Error& e) {
                EXPECT_NE(std::string(e.what()).find("left as it was"), std::string::npos) << e.what();
            }
        }
        EXPECT_EQ(Snapshot(dir), before) << "fault after " << fail_after << " moves";
    }
    testing::FailPublishAfter(-1);
    fs::remove_all(dir);
}

TEST(StagedFolder, RefusesToReplaceAFolderBeforeMovingAnything) {
    const fs::path dir = gh::test::ScratchDir("io_staged");
    fs::remove_all(dir);
    fs::create_directories(dir / "b.png");
    WriteFileAtomic((dir / "a.png").string(), "old a");
    const auto before = Snapshot(dir);
    {
        StagedFolder stage(dir.string());
        Stage(stage, {{"a.png", "new a"}, {"b.png", "new b"}});
        EXPECT_THROW(stage.Publish(), Error);
    }
    EXPECT_EQ(Snapshot(dir), before);
    EXPECT_THROW(StagedFolder((dir / "a.png").string()), Error);  // a file, not a folder
    StagedFolder stage(dir.string());
    EXPECT_THROW(stage.File("../escape"), Error);
    fs::remove_all(dir);
}

}  // namespace
}  // namespace gh::io
