// flowclas_train killed at random moments (SIGKILL, some of them inside a checkpoint write made
// slow by FLOWCLAS_SLOW_WRITE_US) and resumed each time: the run folder always holds a checkpoint
// that loads, the log ends with each step exactly once and no torn line, and the final checkpoint
// is byte-identical to an uninterrupted run's. A full disk (RLIMIT_FSIZE) and a run folder that
// cannot be written are one-line errors that keep the previous checkpoint as it was.
//
// FLOWCLAS_CRASH_KILLS sets the number of kills (3 by default, as CI runs it; 20 for the full
// version: FLOWCLAS_CRASH_KILLS=20 ctest -R crash_safety).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "graph/archive.h"
#include "tests/apps/train_child.h"

namespace flowclas {
namespace {

namespace fs = std::filesystem;
using testing::FreshRunDir;
using testing::ReadBytes;
using testing::StartTrain;
using testing::WaitTrain;
using testing::With;

// A tiny run of `steps` steps.
std::vector<std::string> Tiny(int steps) {
  return {"--steps=" + std::to_string(steps), "--blocks=1", "--batch=2", "--crop_height=64",
          "--crop_width=128", "--loader_threads=1", "--checkpoint_every=3", "--proj_dim=8",
          "--log_every=100"};
}

fs::path FreshDir(const std::string& name) { return FreshRunDir("crash_safety_" + name); }

TEST(CrashSafety, RandomKillsThenResumeEndLikeTheStraightRun) {
  const char* env = std::getenv("FLOWCLAS_CRASH_KILLS");
  const int kills = env ? std::atoi(env) : 3;
  const int steps = 16 + 6 * kills;  // long enough that every kill lands before the end
  const std::vector<std::string> tiny = Tiny(steps);
  const fs::path straight = FreshDir("straight"), killed = FreshDir("killed");
  ASSERT_EQ(WaitTrain(StartTrain(With(tiny, {"--run_dir=" + straight.string()}))), 0);
  const std::string reference = ReadBytes(straight / "checkpoint.bin");
  ASSERT_FALSE(reference.empty());

  std::mt19937 rng(20261216);
  std::uniform_int_distribution<int> delay_ms(500, 6000);
  int survived = 0, inside_a_write = 0;
  for (int k = 0; k < kills; ++k) {
    const bool resumable = fs::exists(killed / "checkpoint.bin");
    const std::vector<std::string> args =
        resumable ? std::vector<std::string>{"--resume=" + killed.string()}
                  : With(tiny, {"--run_dir=" + killed.string()});
    // 20 ms per 4 KiB written: a checkpoint takes ~0.1-1 s.
    const testing::TrainChild c = StartTrain(args, {.slow_write_us = "20000"});
    std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms(rng)));
    kill(c.pid, SIGKILL);
    const int code = WaitTrain(c);
    if (code == 0) break;  // it finished before the kill
    ++survived;
    inside_a_write += fs::exists(killed / "checkpoint.bin.tmp");
    if (fs::exists(killed / "checkpoint.bin")) {
      EXPECT_NO_THROW(Archive::Load((killed / "checkpoint.bin").string())) << "after kill " << k;
    }
  }
  std::cout << "[ crash    ] " << survived << " SIGKILLs survived, " << inside_a_write
            << " of them inside a checkpoint write\n";
  const bool resumable = fs::exists(killed / "checkpoint.bin");
  ASSERT_EQ(WaitTrain(StartTrain(resumable ? std::vector<std::string>{"--resume=" + killed.string()}
                                           : With(tiny, {"--run_dir=" + killed.string()}))),
            0);
  EXPECT_EQ(ReadBytes(killed / "checkpoint.bin"), reference) << "final checkpoint differs";
  std::ifstream log(killed / "log.jsonl");
  int expected = 0;
  for (std::string line; std::getline(log, line); ++expected) {
    const nlohmann::json record = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(record.is_discarded()) << "torn line " << expected << ": " << line;
    EXPECT_EQ(record["step"], expected) << "each step once, in order";
  }
  EXPECT_EQ(expected, steps);
}

TEST(CrashSafety, FullDiskIsAnErrorAndKeepsTheCheckpoint) {
  const fs::path dir = FreshDir("full_disk");
  ASSERT_EQ(WaitTrain(StartTrain(With(Tiny(4), {"--run_dir=" + dir.string()}))), 0);
  const std::string before = ReadBytes(dir / "checkpoint.bin");
  const rlim_t limit = before.size() / 2;  // room for config.json and the log, not a checkpoint
  const int code =
      WaitTrain(StartTrain({"--resume=" + dir.string(), "--steps=8"}, {.setup = [limit] {
                             // A write past the limit then fails with EFBIG instead of killing.
                             signal(SIGXFSZ, SIG_IGN);
                             const rlimit r{limit, limit};
                             setrlimit(RLIMIT_FSIZE, &r);
                           }}));
  EXPECT_EQ(code, 1);
  EXPECT_EQ(ReadBytes(dir / "checkpoint.bin"), before);
  EXPECT_FALSE(fs::exists(dir / "checkpoint.bin.tmp"));
  EXPECT_NO_THROW(Archive::Load((dir / "checkpoint.bin").string()));
}

// True when user nobody (65534) can reach `path` with `mode` (access(2) bits): checked in a
// child that drops to that user, as the run below will.
bool NobodyCanAccess(const fs::path& path, int mode) {
  const pid_t pid = fork();
  if (pid == 0)
    _exit(setgid(65534) == 0 && setuid(65534) == 0 && access(path.c_str(), mode) == 0 ? 0 : 1);
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0;
}

TEST(CrashSafety, ReadOnlyRunFolderIsAnErrorAndKeepsTheCheckpoint) {
  const fs::path dir = FreshDir("read_only");
  // Root ignores permissions, so as root the child drops to nobody; otherwise the mode bits
  // suffice. Nobody may not reach this build (a clone in /root, or in any 0700 folder), so as root
  // the child runs a copy of the binary in a folder of its own that everyone can read (the binary
  // links our libraries statically: the copy is the same program).
  const bool as_root = geteuid() == 0;
  std::string program;
  if (as_root) {
    const fs::path bin = FreshDir("read_only_bin");
    fs::create_directories(bin);
    fs::permissions(bin, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                             fs::perms::others_read | fs::perms::others_exec);
    program = (bin / "flowclas_train").string();
    fs::copy_file(std::string(FLOWCLAS_APPS_DIR) + "/flowclas_train", program);
    if (!NobodyCanAccess(program, X_OK))
      GTEST_SKIP() << "as root this test runs the binary as user nobody, who cannot reach "
                   << program << " (the test temp dir " << ::testing::TempDir()
                   << " or a folder above it is closed to other users)";
  }
  ASSERT_EQ(WaitTrain(StartTrain(With(Tiny(4), {"--run_dir=" + dir.string()}))), 0);
  const std::string before = ReadBytes(dir / "checkpoint.bin");
  fs::permissions(dir, fs::perms::owner_read | fs::perms::owner_exec | fs::perms::group_read |
                           fs::perms::group_exec | fs::perms::others_read | fs::perms::others_exec);
  const int code =
      WaitTrain(StartTrain({"--resume=" + dir.string(), "--steps=8"},
                           {.setup =
                                [as_root] {
                                  if (as_root && (setgid(65534) != 0 || setuid(65534) != 0))
                                    _exit(126);
                                },
                            .program = program}));
  fs::permissions(dir, fs::perms::owner_all, fs::perm_options::add);
  if (as_root) fs::remove_all(fs::path(program).parent_path());
  ASSERT_NE(code, 126) << "could not drop to user nobody";
  ASSERT_NE(code, 127) << "cannot run " << (program.empty() ? FLOWCLAS_APPS_DIR : program);
  EXPECT_EQ(code, 1);
  EXPECT_EQ(ReadBytes(dir / "checkpoint.bin"), before);
  EXPECT_NO_THROW(Archive::Load((dir / "checkpoint.bin").string()));
}

}  // namespace
}  // namespace flowclas
