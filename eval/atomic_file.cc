#include "eval/atomic_file.h"

#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace flowclas::eval {

namespace fs = std::filesystem;

std::string TempPathFor(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) throw std::runtime_error(path + ": cannot create folder " + parent.string());
  return path + ".tmp";
}

void CommitTempFile(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error(path + ": cannot rename the temporary file into place");
  }
}

void WriteFileAtomically(const std::string& path, const std::string& bytes) {
  const std::string tmp = TempPathFor(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error(path + ": cannot open " + tmp + " for writing");
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error(path + ": write failed");
    }
  }
  CommitTempFile(tmp, path);
}

}  // namespace flowclas::eval
