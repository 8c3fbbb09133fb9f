#include "graph/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <stdexcept>

namespace flowclas {

namespace fs = std::filesystem;

namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& tmp, const std::string& what) {
  std::error_code ec;
  if (!tmp.empty()) fs::remove(tmp, ec);
  throw std::runtime_error(path + ": " + what);
}

std::string ErrnoText() { return std::strerror(errno); }

// fsync of an existing file (or folder), so that the rename publishes bytes that are on the disk.
bool SyncPath(const std::string& p, int flags) {
  const int fd = ::open(p.c_str(), flags);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  ::close(fd);
  return ok;
}

// Renames the flushed `tmp` over `path`; the rename is durable once the folder is synced too (a
// failure of that last sync loses nothing).
void Publish(const std::string& tmp, const std::string& path) {
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) Fail(path, tmp, "cannot move the written file into place: " + ec.message());
  const fs::path parent = fs::path(path).parent_path();
  SyncPath(parent.empty() ? "." : parent.string(), O_RDONLY | O_DIRECTORY);
}

}  // namespace

std::string TempPathFor(const std::string& path) {
  const fs::path parent = fs::path(path).parent_path();
  std::error_code ec;
  if (!parent.empty()) fs::create_directories(parent, ec);
  if (ec) throw std::runtime_error(path + ": cannot create folder " + parent.string() + ": " + ec.message());
  return path + ".tmp";
}

void CommitTempFile(const std::string& tmp, const std::string& path) {
  if (!SyncPath(tmp, O_RDONLY)) Fail(path, tmp, "cannot flush '" + tmp + "' to the disk: " + ErrnoText());
  Publish(tmp, path);
}

void WriteFileAtomically(const std::string& path, std::string_view bytes) {
  static const long slow_us = [] {
    const char* v = std::getenv("FLOWCLAS_SLOW_WRITE_US");
    return v ? std::atol(v) : 0L;
  }();
  const size_t chunk = slow_us > 0 ? 4096 : bytes.size();
  const std::string tmp = TempPathFor(path);
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0) Fail(path, "", "cannot open '" + tmp + "' for writing: " + ErrnoText());
  size_t done = 0;
  while (done < bytes.size()) {
    if (slow_us > 0) ::usleep(static_cast<useconds_t>(slow_us));
    const ssize_t n = ::write(fd, bytes.data() + done, std::min(chunk, bytes.size() - done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const std::string why = n < 0 ? ErrnoText() : "no progress";
      ::close(fd);
      Fail(path, tmp, "write failed (disk full?): " + why);
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    const std::string why = ErrnoText();
    ::close(fd);
    Fail(path, tmp, "cannot flush '" + tmp + "' to the disk: " + why);
  }
  if (::close(fd) != 0) Fail(path, tmp, "write failed on close: " + ErrnoText());
  Publish(tmp, path);
}

}  // namespace flowclas
