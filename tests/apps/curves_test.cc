// flowclas_train --diagnose_every through the command line (the diagnostics on their steps, the
// setting kept by --resume, the checkpoint the same as without), and flowclas_curves drawing the
// run's log.jsonl (a PNG of the documented size; a torn line is an error naming file and line).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "tests/apps/train_child.h"

namespace {

namespace fs = std::filesystem;
using flowclas::testing::CommandResult;
using flowclas::testing::FreshRunDir;
using flowclas::testing::ReadBytes;

CommandResult RunApp(const std::string& args) {
  return flowclas::testing::RunCommand(std::string(FLOWCLAS_APPS_DIR) + "/" + args);
}

const std::string kTiny =
    " --steps=4 --blocks=1 --batch=2 --crop_height=64 --crop_width=128 --loader_threads=0"
    " --checkpoint_every=2 --proj_dim=8 --threads=1";

TEST(Curves, DiagnosedRunIsKeptOnResumeAndDrawn) {
  const fs::path plain = FreshRunDir("curves_plain"), dir = FreshRunDir("curves_diagnosed");
  CommandResult r = RunApp("flowclas_train" + kTiny + " --run_dir=" + plain.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Diagnosed every 2 steps, stopped after 2 and resumed with --resume alone.
  r = RunApp("flowclas_train" + kTiny +
             " --diagnose_every=2 --stop_after=2 --run_dir=" + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunApp("flowclas_train --resume=" + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Byte equality across processes: the diagnostics only read, the resume restores every state
  // bit, each process picks the same GEMM backend (same machine and environment), and every
  // buffer is 64-byte aligned (graph/aligned_buffer.h), so heap placement does not enter.
  EXPECT_EQ(ReadBytes(plain / "checkpoint.bin"), ReadBytes(dir / "checkpoint.bin"));
  std::ifstream log(dir / "log.jsonl");
  int64_t steps = 0;
  for (std::string line; std::getline(log, line); ++steps) {
    const nlohmann::json record = nlohmann::json::parse(line);
    const int64_t step = record["step"];
    EXPECT_EQ(record.contains("diagnostics"), step % 2 == 0) << line;
    if (step % 2 == 0) {
      EXPECT_GT(record["diagnostics"]["grad_norm"]["flow"]["ml"].get<double>(), 0) << line;
    }
  }
  EXPECT_EQ(steps, 4);

  r = RunApp("flowclas_curves --run=" + dir.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find((dir / "curves.png").string()), std::string::npos) << r.output;
  const cv::Mat png = cv::imread((dir / "curves.png").string());
  ASSERT_FALSE(png.empty());
  EXPECT_EQ(png.size(), cv::Size(1200, 900));
}

TEST(Curves, TornLogLineIsAnErrorNamingFileAndLine) {
  const fs::path dir = FreshRunDir("curves_torn");
  fs::create_directories(dir);
  std::ofstream(dir / "log.jsonl") << R"({"step":0,"loss":1.5,"lr":1e-5})"
                                      "\n"
                                      R"({"step":1,"lo)";
  const CommandResult r = RunApp("flowclas_curves --run=" + dir.string());
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("flowclas_curves: error: " + (dir / "log.jsonl").string() + ":2: "),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(dir / "curves.png"));
}

}  // namespace
