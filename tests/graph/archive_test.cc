// The archive format: round trip, atomic save, and clear errors on bad files.
#include "graph/archive.h"
#include "tests/temp_path.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace flowclas {
namespace {

std::string TempPath(const std::string& name) { return ::flowclas::testing::UniqueTempPath(name); }

Archive Sample() {
  Archive a;
  Tensor<float> t(Shape{2, 3}, std::vector<float>{1, 2, 3, 4, 5, 6.5f});
  a.PutTensor("flow.0.weight", t);
  a.PutTensor("mu", Tensor<double>(Shape{1, 4, 1, 1}, 0.25));
  a.PutInts("flow.0.perm", {2, 0, 1});
  a.PutString("config", "{\"L\": 8}");
  return a;
}

TEST(Archive, RoundTripKeepsEveryEntry) {
  const std::string path = TempPath("round_trip.bin");
  Sample().Save(path);
  const Archive b = Archive::Load(path);
  EXPECT_EQ(b.Names().size(), 4u);
  const Tensor<float> w = b.GetTensor<float>("flow.0.weight", Shape{2, 3});
  EXPECT_EQ(w[5], 6.5f);  // a save/load round trip keeps every bit
  EXPECT_EQ(b.GetTensor<double>("mu")[3], 0.25);
  EXPECT_EQ(b.GetInts("flow.0.perm"), (std::vector<int64_t>{2, 0, 1}));
  EXPECT_EQ(b.GetString("config"), "{\"L\": 8}");
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));
}

TEST(Archive, SubAndMergeNestArchives) {
  Archive ckpt;
  ckpt.Merge("model", Sample());
  ckpt.PutInts("step", {7});
  const Archive model = ckpt.Sub("model");
  EXPECT_EQ(model.Names().size(), 4u);
  EXPECT_TRUE(model.Has("flow.0.perm"));
  EXPECT_FALSE(model.Has("step"));
}

TEST(Archive, TruncatedFileIsRejectedWithItsName) {
  const std::string path = TempPath("truncated.bin");
  Sample().Save(path);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 9);
  try {
    Archive::Load(path);
    FAIL() << "expected ArchiveError";
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(Archive, FlippedByteFailsTheChecksum) {
  const std::string path = TempPath("corrupt.bin");
  Sample().Save(path);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(40);
    f.put('\x7f');
  }
  try {
    Archive::Load(path);
    FAIL() << "expected ArchiveError";
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find("checksum"), std::string::npos) << e.what();
  }
}

TEST(Archive, MissingFileAndWrongShapeAreClearErrors) {
  EXPECT_THROW(Archive::Load(TempPath("does_not_exist.bin")), ArchiveError);
  const Archive a = Sample();
  try {
    a.GetTensor<float>("flow.0.weight", Shape{3, 2});
    FAIL();
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find("[2, 3]"), std::string::npos) << e.what();
  }
  EXPECT_THROW(a.GetInts("mu"), ArchiveError);
  EXPECT_THROW(a.GetString("nothing"), ArchiveError);
}

TEST(Archive, FailedSaveKeepsThePreviousFile) {
  const std::string path = TempPath("kept.bin");
  Sample().Save(path);
  const auto size = std::filesystem::file_size(path);
  // The temporary file cannot be made (a folder stands in its place): the save fails naming the
  // file, and the previous checkpoint is untouched.
  std::filesystem::create_directories(path + ".tmp/blocker");
  try {
    Sample().Save(path);
    FAIL() << "expected ArchiveError";
  } catch (const ArchiveError& e) {
    EXPECT_EQ(std::string(e.what()).rfind(path + ": cannot open", 0), 0u) << e.what();
  }
  std::filesystem::remove_all(path + ".tmp");
  EXPECT_EQ(std::filesystem::file_size(path), size);
  EXPECT_NO_THROW(Archive::Load(path));
}

TEST(Archive, Crc32MatchesTheStandardCheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(Crc32(s, 9), 0xCBF43926u);
}

}  // namespace
}  // namespace flowclas
