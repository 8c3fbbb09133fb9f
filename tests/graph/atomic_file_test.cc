// The one atomic file writer: a write replaces the file whole, and a write that fails (the target
// cannot be replaced, the folder cannot be made) leaves the old file as it was and no temporary.
#include "graph/atomic_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "tests/error_of.h"
#include "tests/file_bytes.h"
#include "tests/temp_path.h"

namespace flowclas {
namespace {

namespace fs = std::filesystem;

using testing::ReadBytes;

fs::path FreshDir(const std::string& name) {
  const fs::path dir = ::flowclas::testing::UniqueTempPath("atomic_file_" + name);
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

TEST(AtomicFile, WritesAndReplacesWholeFilesCreatingFolders) {
  const fs::path dir = FreshDir("write");
  const std::string path = (dir / "a/b/out.bin").string();
  WriteFileAtomically(path, std::string("first\0version", 13));
  EXPECT_EQ(ReadBytes(path), std::string("first\0version", 13));
  WriteFileAtomically(path, "2");
  EXPECT_EQ(ReadBytes(path), "2");
  EXPECT_FALSE(fs::exists(path + ".tmp"));
}

TEST(AtomicFile, AFailedWriteKeepsTheOldFileAndLeavesNoTemporary) {
  const fs::path dir = FreshDir("fail");
  // The target is a non-empty folder: the rename over it fails after the bytes were written.
  fs::create_directories(dir / "target" / "inside");
  const std::string target = (dir / "target").string();
  const std::string error = testing::ErrorOf<std::runtime_error>([&] { WriteFileAtomically(target, "x"); });
  EXPECT_EQ(error.rfind(target + ": cannot move the written file into place", 0), 0u) << error;
  EXPECT_TRUE(fs::is_directory(dir / "target" / "inside"));
  EXPECT_FALSE(fs::exists(target + ".tmp"));
  // A parent that is a file: the folder cannot be made.
  std::ofstream(dir / "file") << "keep";
  const std::string nested = (dir / "file" / "x.bin").string();
  EXPECT_EQ(testing::ErrorOf<std::runtime_error>([&] { WriteFileAtomically(nested, "x"); })
                .rfind(nested + ": cannot create folder", 0),
            0u);
  EXPECT_EQ(ReadBytes(dir / "file"), "keep");
}

TEST(AtomicFile, TempFileCommitIsAtomicToo) {
  const fs::path dir = FreshDir("commit");
  const std::string path = (dir / "x.h5").string();
  WriteFileAtomically(path, "old");
  const std::string tmp = TempPathFor(path);
  std::ofstream(tmp) << "new";
  CommitTempFile(tmp, path);
  EXPECT_EQ(ReadBytes(path), "new");
  EXPECT_FALSE(fs::exists(tmp));
  EXPECT_THROW(CommitTempFile(tmp, path), std::runtime_error);  // nothing to commit
  EXPECT_EQ(ReadBytes(path), "new");
}

}  // namespace
}  // namespace flowclas
