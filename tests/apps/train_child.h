#ifndef FLOWCLAS_TESTS_APPS_TRAIN_CHILD_H_
#define FLOWCLAS_TESTS_APPS_TRAIN_CHILD_H_

// flowclas_train as a child process, for the tests that kill or interrupt it:
//
//   const TrainChild c = StartTrain({"--steps=20", "--run_dir=" + dir}, {.stderr_path = err});
//   kill(c.pid, SIGINT);
//   const int code = WaitTrain(c);          // exit code, or -signal when a signal ended it
//
// The child's stdout goes to /dev/null, its stderr to `stderr_path` (or stays the test's).
//
// And for the tests that only need a command's outcome (Mpirun(N) + " " + command: on N ranks):
//
//   const CommandResult r = RunCommand(apps + "/flowclas_eval --checkpoint=" + dir);
//   EXPECT_EQ(r.exit_code, 1);  EXPECT_NE(r.output.find("error"), std::string::npos);

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <string>
#include <thread>
#include <vector>

#include "tests/file_bytes.h"

namespace flowclas::testing {

struct TrainChildOptions {
  std::function<void()> setup;  // runs in the child before exec (limits, identity)
  std::string slow_write_us;    // FLOWCLAS_SLOW_WRITE_US for the child, when not empty
  std::string stderr_path;      // where the child's stderr goes, when not empty
  std::string program;          // the binary to run, when not this build's flowclas_train
};

struct TrainChild {
  pid_t pid = -1;
};

inline TrainChild StartTrain(const std::vector<std::string>& args,
                             const TrainChildOptions& options = {}) {
  TrainChild c;
  c.pid = fork();
  if (c.pid == 0) {
    if (options.setup) options.setup();
    if (!options.slow_write_us.empty())
      setenv("FLOWCLAS_SLOW_WRITE_US", options.slow_write_us.c_str(), 1);
    if (!freopen("/dev/null", "w", stdout)) _exit(125);
    if (!options.stderr_path.empty() && !freopen(options.stderr_path.c_str(), "w", stderr))
      _exit(125);
    std::vector<std::string> all = {options.program.empty()
                                        ? std::string(FLOWCLAS_APPS_DIR) + "/flowclas_train"
                                        : options.program};
    all.insert(all.end(), args.begin(), args.end());
    std::vector<char*> argv;
    for (std::string& a : all) argv.push_back(a.data());
    argv.push_back(nullptr);
    execv(argv[0], argv.data());
    _exit(127);
  }
  return c;
}

// The exit code, or -signal when a signal ended the child.
inline int WaitTrain(const TrainChild& c) {
  int status = 0;
  waitpid(c.pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
}

// As WaitTrain, but a child still running after `limit` is killed and reported as kHung.
constexpr int kHung = 1000;
inline int WaitTrainAtMost(const TrainChild& c, std::chrono::seconds limit) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  for (;;) {
    int status = 0;
    if (waitpid(c.pid, &status, WNOHANG) == c.pid)
      return WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    if (std::chrono::steady_clock::now() > deadline) {
      kill(c.pid, SIGKILL);
      waitpid(c.pid, &status, 0);
      return kHung;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
}

struct CommandResult {
  int exit_code;       // -1 when a signal ended it
  std::string output;  // stdout and stderr
  double seconds;      // wall time
};

// Runs `cmd` through the shell with stderr joined to stdout, and waits for it.
inline CommandResult RunCommand(const std::string& cmd) {
  const auto start = std::chrono::steady_clock::now();
  FILE* pipe = popen((cmd + " 2>&1").c_str(), "r");
  std::string out;
  char buf[4096];
  while (size_t n = fread(buf, 1, sizeof(buf), pipe)) out.append(buf, n);
  const int status = pclose(pipe);
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out,
          std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count()};
}

inline std::vector<std::string> With(std::vector<std::string> a,
                                     const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// mpirun on localhost with `ranks` processes, as root if need be, more ranks than cores allowed.
// In an AddressSanitizer tree the ranks run without LeakSanitizer: Open MPI keeps allocations from
// MPI_Init to exit that it never frees, which is no finding of ours (ASan's other checks stay on;
// the single-process runs, which never initialise MPI, keep it).
inline std::string Mpirun(int ranks) {
#if defined(__SANITIZE_ADDRESS__)
  // Through env(1), so that the command also works after `exec` or `timeout`.
  const std::string asan = "env ASAN_OPTIONS=\"$ASAN_OPTIONS:detect_leaks=0\" ";
#else
  const std::string asan;
#endif
  return asan + "mpirun --allow-run-as-root --oversubscribe -np " + std::to_string(ranks);
}

// An empty folder under the test temp dir, unique to this process.
inline std::filesystem::path FreshRunDir(const std::string& name) {
  const std::filesystem::path dir =
      std::filesystem::path(::testing::TempDir()) / (name + "_" + std::to_string(getpid()));
  std::filesystem::remove_all(dir);
  return dir;
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_APPS_TRAIN_CHILD_H_
