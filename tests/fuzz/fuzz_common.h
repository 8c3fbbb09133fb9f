#ifndef FLOWCLAS_TESTS_FUZZ_FUZZ_COMMON_H_
#define FLOWCLAS_TESTS_FUZZ_FUZZ_COMMON_H_

// Shared by the fuzz targets. A reader's contract is: bad bytes throw std::runtime_error (or a
// subclass) naming the input; anything else — a crash, a sanitizer report, another exception type
// (cv::Exception, std::bad_alloc, std::out_of_range, std::invalid_argument from deep inside) —
// escapes the target and is a finding.

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace flowclas::fuzz {

inline std::vector<unsigned char> Bytes(const uint8_t* data, size_t size) {
  return std::vector<unsigned char>(data, data + size);
}

inline std::string Text(const uint8_t* data, size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// Runs `f`, swallowing only the documented error type.
template <typename F>
void ExpectOnlyRuntimeErrors(F&& f) {
  try {
    f();
  } catch (const std::runtime_error&) {
  }
}

// For readers that open a path (the archive, the weight files): `bytes` written to one file per
// process and target under $TMPDIR (tmpfs in practice), removed when the execution ends.
class InputFile {
 public:
  InputFile(const char* target, const char* bytes, size_t size) : path_(PathFor(target)) {
    std::ofstream(path_, std::ios::binary | std::ios::trunc)
        .write(bytes, static_cast<std::streamsize>(size));
  }
  ~InputFile() { std::remove(path_.c_str()); }
  const std::string& path() const { return path_; }

 private:
  static std::string PathFor(const char* target) {
    const char* tmp = std::getenv("TMPDIR");
    return std::string(tmp && *tmp ? tmp : "/tmp") + "/flowclas_fuzz_" + target + "_" +
           std::to_string(getpid()) + ".bin";
  }
  std::string path_;
};

}  // namespace flowclas::fuzz

#endif  // FLOWCLAS_TESTS_FUZZ_FUZZ_COMMON_H_
