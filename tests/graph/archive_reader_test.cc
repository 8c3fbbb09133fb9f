// The archive reader against hostile files (fuzz findings of tests/fuzz/archive_fuzz.cc, each kept
// as a regression input in tests/fuzz/corpus/archive/ too): every bad file is an ArchiveError
// naming it, never undefined behaviour or another exception type.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "graph/archive.h"
#include "tests/temp_path.h"

namespace flowclas {
namespace {

// "FLOWCLAS", version 1, one float tensor entry "t" with the given dims and `payload` bytes of
// data, then the right CRC: only the parser behind the checksum can refuse it.
std::string WriteArchive(const std::string& name, const std::vector<int64_t>& dims,
                         size_t payload) {
  std::string b = "FLOWCLAS";
  auto put = [&](const void* p, size_t n) { b.append(static_cast<const char*>(p), n); };
  const uint32_t version = 1, count = 1, len = 1;
  put(&version, 4);
  put(&count, 4);
  put(&len, 4);
  b += "t";
  b.push_back(1);  // float tensor
  b.push_back(static_cast<char>(dims.size()));
  for (int64_t d : dims) put(&d, 8);
  b.append(payload, '\0');
  const uint32_t crc = Crc32(b.data(), b.size());
  put(&crc, 4);
  const std::string path = ::flowclas::testing::UniqueTempPath(name);
  std::ofstream(path, std::ios::binary) << b;
  return path;
}

void ExpectArchiveError(const std::string& path, const std::string& what) {
  try {
    Archive::Load(path);
    FAIL() << "loaded " << path;
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
  }
}

TEST(ArchiveReader, DimensionsWhoseProductOverflowsAreCorrupt) {
  // Fuzz finding: 17732923532771330 * 7349874592015384576 overflowed int64 in Shape::numel().
  ExpectArchiveError(WriteArchive("overflow.bin", {17732923532771330, 7349874592015384576}, 8),
                     "corrupt shape");
  ExpectArchiveError(WriteArchive("huge.bin", {int64_t{1} << 40, int64_t{1} << 40}, 8),
                     "corrupt shape");
  // Second finding: numel() multiplies in order, so a zero after two huge dimensions came too late.
  ExpectArchiveError(WriteArchive("zero_last.bin", {1, 3315714752512, 8589934592, 0}, 0),
                     "corrupt shape");
}

TEST(ArchiveReader, NegativeDimensionIsAnArchiveError) {
  ExpectArchiveError(WriteArchive("negative.bin", {-2, 2}, 0), "corrupt shape");
}

TEST(ArchiveReader, ShapeAndDataMustAgree) {
  ExpectArchiveError(WriteArchive("short.bin", {2, 3}, 20), "truncated data");
  const Archive a = Archive::Load(WriteArchive("ok.bin", {2, 3}, 24));
  EXPECT_EQ(a.GetTensor<float>("t", Shape{2, 3}).numel(), 6);
  // Fuzz finding: an empty entry passed a null pointer to memcpy (UBSan in the sanitizer tree).
  const Archive z = Archive::Load(WriteArchive("zero.bin", {0, 1 << 30}, 0));
  EXPECT_EQ(z.GetTensor<float>("t").numel(), 0);
}

}  // namespace
}  // namespace flowclas
