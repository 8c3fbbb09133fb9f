#ifndef FLOWCLAS_TESTS_FILE_BYTES_H_
#define FLOWCLAS_TESTS_FILE_BYTES_H_

// A whole file's bytes, for the tests that compare what a run wrote (empty when it cannot be
// read: the comparison then fails, naming the file).
//
//   EXPECT_EQ(ReadBytes(dir / "checkpoint.bin"), before);

#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace flowclas::testing {

inline std::string ReadBytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_FILE_BYTES_H_
