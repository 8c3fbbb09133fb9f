#ifndef FLOWCLAS_TESTS_TEMP_PATH_H_
#define FLOWCLAS_TESTS_TEMP_PATH_H_

// A file or folder name that no other process uses, in a folder of this process's own that is
// removed when the process exits.
//
//   const std::string path = testing::UniqueTempPath("adamw_state.bin");
//   // <TempDir()>/flowclas_test_<pid>/adamw_state.bin
//
// TempDir() is /tmp/ unless $TEST_TMPDIR is set: one folder for every user and every checkout
// that runs the suite at the same time. A fixed name there may be another user's file (which a
// non-root user cannot replace: the test would fail on EACCES, not on what it checks) or be
// rewritten halfway by a concurrent run of the same test from another build. The process id
// makes the folder this process's own (ctest -j runs each test in a process of its own); the
// name keeps its extension, which some readers look at (OpenCV DNN picks the model format by it).

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <system_error>

namespace flowclas::testing {

inline std::string UniqueTempPath(const std::string& name) {
  static const struct ProcessDir {
    pid_t owner = getpid();
    std::filesystem::path path =
        std::filesystem::path(::testing::TempDir()) / ("flowclas_test_" + std::to_string(owner));
    ProcessDir() { std::filesystem::create_directories(path); }
    ~ProcessDir() {
      if (getpid() != owner) return;  // a forked child (a death test) exiting: not its folder
      std::error_code ignored;        // nothing to report at exit
      std::filesystem::remove_all(path, ignored);
    }
  } dir;
  return (dir.path / name).string();
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_TEMP_PATH_H_
