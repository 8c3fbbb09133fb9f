#ifndef FLOWCLAS_TESTS_PLACEMENT_H_
#define FLOWCLAS_TESTS_PLACEMENT_H_

// One computation, one result, wherever its memory lies (issue 28; graph/aligned_buffer.h).
//
//   TEST(Dinov2Vit, ForwardDoesNotDependOnWhereItsMemoryLies) {
//     const Dinov2Vit<float> vit(...);
//     testing::ExpectPlacementIndependent([&] { return testing::BytesOf(vit.Forward(x, tap)); });
//   }
//
// `compute` returns its result's raw bytes. It runs
//   - in this process, with the heap shifted by 16 to 112 bytes of live allocations made first
//     (the buffers the computation allocates land elsewhere, at other addresses mod 64), and
//   - in fresh processes: this test re-executed from /proc/self/exe (--gtest_filter=<this test>),
//     with environments 8 bytes to 4 KiB longer (the kernel puts the environment above the main
//     thread's stack, so its stack starts elsewhere) and their heaps shifted too.
// Every run must give the same bytes: bit equality is the point here, since it is one computation
// on one input in one binary. In a re-executed child (FLOWCLAS_PLACEMENT_OUT set) the call only
// computes, writes the bytes and returns; the test's other assertions then run there too.

#include <fcntl.h>
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <memory>
#include <string>
#include <vector>

#include "tests/file_bytes.h"
#include "tests/temp_path.h"

extern char** environ;

namespace flowclas::testing {

// The raw bytes of a tensor's values.
template <typename T>
std::string BytesOf(const T& tensor) {
  return std::string(reinterpret_cast<const char*>(tensor.data()),
                     static_cast<size_t>(tensor.numel()) * sizeof(*tensor.data()));
}

namespace placement {

// `shift` live allocations, of 16 k + 8 shift bytes (k = 1 .. shift), freed on destruction.
class HeapShift {
 public:
  explicit HeapShift(int shift) {
    for (int k = 1; k <= shift; ++k) blocks_.emplace_back(new char[16 * k + 8 * shift]);
  }

 private:
  std::vector<std::unique_ptr<char[]>> blocks_;
};

// Runs this test alone in a fresh copy of the binary with `extra` added to the environment and
// its output written to `log`; returns its exit status (0 when the child test passed).
inline int RunChild(const std::vector<std::string>& extra, const std::string& log) {
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string filter =
      std::string("--gtest_filter=") + info->test_suite_name() + "." + info->name();
  std::string exe = "/proc/self/exe";
  std::vector<char*> argv = {exe.data(), filter.data(), nullptr};
  std::vector<std::string> env_strings = extra;
  std::vector<char*> envp;
  for (char** e = environ; *e; ++e)
    if (std::strncmp(*e, "FLOWCLAS_PLACEMENT_", 19) != 0) envp.push_back(*e);
  for (std::string& s : env_strings) envp.push_back(s.data());
  envp.push_back(nullptr);
  // The child's output goes to `log`, which the caller prints when the child failed.
  posix_spawn_file_actions_t io;
  posix_spawn_file_actions_init(&io);
  posix_spawn_file_actions_addopen(&io, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&io, 1, 2);
  pid_t pid = 0;
  const int spawned = posix_spawn(&pid, exe.c_str(), &io, nullptr, argv.data(), envp.data());
  posix_spawn_file_actions_destroy(&io);
  if (spawned != 0) return -1;
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace placement

inline void ExpectPlacementIndependent(const std::function<std::string()>& compute) {
  if (const char* out = std::getenv("FLOWCLAS_PLACEMENT_OUT")) {  // a re-executed child
    const char* shift = std::getenv("FLOWCLAS_PLACEMENT_SHIFT");
    const placement::HeapShift held(shift ? std::atoi(shift) : 0);
    std::ofstream(out, std::ios::binary) << compute();
    return;
  }
  const std::string reference = compute();
  ASSERT_FALSE(reference.empty());
  for (int shift = 1; shift <= 7; ++shift) {
    const placement::HeapShift held(shift);
    EXPECT_TRUE(compute() == reference) << "in this process, the heap shifted by " << shift;
  }
  const std::string out = UniqueTempPath("placement.bin"), log = UniqueTempPath("placement.log");
  // Environment sizes: every offset mod 64 in steps of 8, and a few pages more.
  const int pads[] = {8, 16, 24, 32, 40, 48, 56, 1000, 4100};
  for (size_t i = 0; i < std::size(pads); ++i) {
    std::filesystem::remove(out);
    const int code = placement::RunChild(
        {"FLOWCLAS_PLACEMENT_OUT=" + out, "FLOWCLAS_PLACEMENT_SHIFT=" + std::to_string(i % 4),
         "FLOWCLAS_PLACEMENT_PAD=" + std::string(pads[i], 'x')},
        log);
    ASSERT_EQ(code, 0) << "the re-executed test failed (environment " << pads[i]
                       << " bytes longer):\n"
                       << ReadBytes(log);
    EXPECT_TRUE(ReadBytes(out) == reference)
        << "in a fresh process whose environment is " << pads[i]
        << " bytes longer, heap shifted by " << i % 4;
  }
  std::filesystem::remove(out);
  std::filesystem::remove(log);
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_PLACEMENT_H_
