// flowclas_train on real data interrupted with SIGINT at random moments, on a loaded machine, and
// resumed each time: every interrupt ends in the "interrupted at step N" message, exit code 0 and
// a checkpoint that loads, within a minute (never a crash, a hang or a lost step); the log holds
// each step once. The run is the real configuration at a small size: CamVid frames with COCO
// outliers through the ONNX ESPNetv2 encoder (OpenCV DNN), two prefetching loader threads, one
// compute thread, and two spinning threads in this process loading the cores.
//
// FLOWCLAS_SOAK_INTERRUPTS sets the number of interrupts (3 by default, as CI runs it; the full
// version: FLOWCLAS_SOAK_INTERRUPTS=20 ctest -R interrupt_soak). Needs ../shared/data.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "graph/archive.h"
#include "tests/apps/train_child.h"
#include "tests/test_data.h"

namespace flowclas {
namespace {

namespace fs = std::filesystem;
using testing::FreshRunDir;
using testing::ReadBytes;
using testing::StartTrain;
using testing::WaitTrainAtMost;
using testing::With;

// True once the process has installed a SIGINT handler (the "caught" mask of /proc/PID/status).
bool CatchesSigint(pid_t pid) {
  std::ifstream status("/proc/" + std::to_string(pid) + "/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("SigCgt:", 0) == 0) return (std::stoull(line.substr(7), nullptr, 16) >> (SIGINT - 1)) & 1;
  return false;
}

// Two threads spinning for as long as the object lives.
class CpuLoad {
 public:
  CpuLoad() {
    for (int i = 0; i < 2; ++i)
      threads_.emplace_back([this] {
        volatile double x = 1;
        while (!stop_) x = x * 1.0000001 + 1e-9;
      });
  }
  ~CpuLoad() {
    stop_ = true;
    for (std::thread& t : threads_) t.join();
  }

 private:
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
};

TEST(InterruptSoak, RealDataRunsInterruptedAtRandomMomentsStopCleanlyAndResume) {
  REQUIRE_SHARED_DATA(camvid, "camvid");
  REQUIRE_SHARED_DATA(coco, "coco_tiny");
  REQUIRE_SHARED_DATA(encoders, "encoders");
  const char* env = std::getenv("FLOWCLAS_SOAK_INTERRUPTS");
  const int interrupts = env ? std::atoi(env) : 3;
  // More than the interrupts reach: each runs at most ~12 s of steps (1.5 steps/s measured here on
  // a loaded machine; 150 interrupts ran past 1000 steps, and a finished run cannot be interrupted).
  const int steps = std::max(1000, 100 * interrupts);
  const fs::path dir = FreshRunDir("interrupt_soak");
  const std::string err = (dir.string() + ".stderr");
  const std::vector<std::string> run = {
      "--data=camvid,map=cityscapes:" + camvid, "--outliers=coco:" + coco,
      "--encoder=espnetv2_s2.0_cityscapes", "--mode=full", "--steps=" + std::to_string(steps),
      "--blocks=2", "--batch=2", "--crop_height=128", "--crop_width=256", "--threads=1",
      "--loader_threads=2", "--checkpoint_every=4", "--log_every=1000",
      "--run_dir=" + dir.string()};

  const CpuLoad load;
  std::mt19937 rng(20261216);
  // From start-up (data, encoder, model) to a few steps in: an interrupt may land anywhere once
  // the binary handles SIGINT (before that, in the dynamic loader, the default action is right).
  std::uniform_int_distribution<int> delay_ms(0, 12000);
  int clean = 0;
  for (int k = 0; k < interrupts; ++k) {
    const bool resumable = fs::exists(dir / "checkpoint.bin");
    const testing::TrainChild c =
        StartTrain(resumable ? std::vector<std::string>{"--resume=" + dir.string()} : run,
                   {.stderr_path = err});
    for (int i = 0; i < 600 && !CatchesSigint(c.pid); ++i)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    const int wait = delay_ms(rng);
    std::this_thread::sleep_for(std::chrono::milliseconds(wait));
    kill(c.pid, SIGINT);
    const int code = WaitTrainAtMost(c, std::chrono::seconds(120));
    const std::string said = ReadBytes(err);
    ASSERT_NE(code, testing::kHung) << "interrupt " << k << " (after " << wait
                                    << " ms): still running two minutes later\n" << said;
    ASSERT_EQ(code, 0) << "interrupt " << k << " (after " << wait << " ms) ended it with "
                       << (code < 0 ? "signal " + std::to_string(-code)
                                    : "exit code " + std::to_string(code))
                       << "\n" << said;
    EXPECT_NE(said.find("flowclas_train: interrupted at step"), std::string::npos) << said;
    ASSERT_TRUE(fs::exists(dir / "checkpoint.bin")) << "interrupt " << k;
    EXPECT_NO_THROW(Archive::Load((dir / "checkpoint.bin").string())) << "interrupt " << k;
    ++clean;
  }
  std::ifstream log(dir / "log.jsonl");
  int lines = 0;
  double first_peak = 0, last_peak = 0;
  for (std::string line; std::getline(log, line); ++lines) {
    const nlohmann::json record = nlohmann::json::parse(line, nullptr, false);
    ASSERT_FALSE(record.is_discarded()) << "torn line " << lines << ": " << line;
    EXPECT_EQ(record["step"], lines) << "each step once, in order";
    last_peak = record["peak_rss_mib"].get<double>();
    if (lines == 0) first_peak = last_peak;
  }
  std::cout << "[ soak     ] " << clean << " interrupts, each a clean stop; " << lines
            << " steps logged; peak RSS " << first_peak << " -> " << last_peak << " MiB\n";
  fs::remove_all(dir);
  fs::remove(err);
}

}  // namespace
}  // namespace flowclas
