// The training loop in a run folder, on the built-in synthetic scenes and encoder: it writes the
// configuration (which reads back), one log line per step and checkpoints, and a run stopped
// half-way and resumed from its checkpoint ends with the same checkpoint bytes as a straight run;
// --diagnose_every logs the diagnostics on its steps and changes no byte of the checkpoint.
#include "train/training_run.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>

#include "tests/file_bytes.h"
#include "tests/temp_path.h"
#include "tests/tiny_run.h"

namespace flowclas::train {
namespace {

using ::flowclas::testing::ReadBytes;

int CountLines(const std::string& path) {
  std::ifstream in(path);
  int n = 0;
  for (std::string line; std::getline(in, line);) n += !line.empty();
  return n;
}

// The tests' tiny run, checkpointed every 2 of its 4 steps.
RunConfig TinyRun() {
  RunConfig c = testing::TinyRunConfig();
  c.checkpoint_every = 2;
  return c;
}

std::string FreshDir(const std::string& name) {
  const std::string dir = ::flowclas::testing::UniqueTempPath("training_run_test_" + name);
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir;
}

TEST(TrainingRun, WritesConfigLogAndCheckpoints) {
  RunConfig config = TinyRun();
  const RunInputs inputs = OpenRunInputs(config.data);
  ResolveRunConfig(&config, inputs, {});
  EXPECT_EQ(config.trainer.model.flow.channels, inputs.encoder->channels());
  EXPECT_EQ(config.trainer.model.num_classes, inputs.inliers->num_classes());
  const std::string dir = FreshDir("plain");
  TrainingRun run(config, inputs, dir, "", {{"flags", {{"steps", "4"}}}});
  int calls = 0;
  EXPECT_TRUE(run.Train({.on_step = [&](const StepReport&) { ++calls; }}));
  EXPECT_EQ(calls, 4);
  EXPECT_EQ(CountLines(dir + "/log.jsonl"), 4);
  std::ifstream log(dir + "/log.jsonl");
  std::string first;
  std::getline(log, first);
  const nlohmann::json record = nlohmann::json::parse(first);
  for (const char* key : {"step", "loss", "ml", "con", "ce", "lovasz", "lr", "grad_norm", "peak_rss_mib"})
    EXPECT_TRUE(record.contains(key)) << key;
  EXPECT_GT(record["peak_rss_mib"].get<double>(), 1.0);
  // The batch's samples by name, one per image of the batch.
  ASSERT_TRUE(record["batch"].is_array());
  EXPECT_EQ(record["batch"].size(), static_cast<size_t>(config.data.loader.batch_size));
  EXPECT_NE(record["batch"][0].get<std::string>().find('+'), std::string::npos) << record["batch"];
  EXPECT_EQ(ToJson(LoadRunConfig(dir)), ToJson(config));
  EXPECT_EQ(model_io::ReadJsonFile(dir + "/config.json")["command"]["flags"]["steps"], "4");
  const Archive checkpoint = Archive::Load(run.checkpoint_path());
  EXPECT_EQ(checkpoint.GetInts("step")[0], 4);
  EXPECT_EQ(checkpoint.GetString("config.encoder"), "builtin");
  EXPECT_FALSE(std::filesystem::exists(run.checkpoint_path() + ".tmp"));
}

TEST(TrainingRun, StoppedAndResumedEndsWithTheStraightRunsCheckpoint) {
  RunConfig config = TinyRun();
  const RunInputs inputs = OpenRunInputs(config.data);
  ResolveRunConfig(&config, inputs, {});
  const std::string straight = FreshDir("straight"), halves = FreshDir("halves");
  TrainingRun(config, inputs, straight).Train();
  {
    TrainingRun first(config, inputs, halves);
    EXPECT_FALSE(first.Train({.should_stop = [&] { return first.trainer().step() >= 1; }}));
    EXPECT_EQ(first.trainer().step(), 1);
  }
  // As a run killed after logging step 1 (but before its next checkpoint) and while writing the
  // line of step 2 leaves its log.
  std::ofstream(halves + "/log.jsonl", std::ios::app) << "{\"step\": 1, \"loss\": 0}\n{\"step\": 2, \"lo";
  TrainingRun second(LoadRunConfig(halves), inputs, halves, halves + "/checkpoint.bin");
  EXPECT_EQ(second.trainer().step(), 1);
  EXPECT_TRUE(second.Train());
  // Byte equality on every CPU and backend: the resume restores every state bit of the run, and
  // the steps after it are the same computation in the same process (same backend; the thread
  // count does not matter: graph/parallel.h). Every tensor and scratch buffer is 64-byte aligned
  // (graph/aligned_buffer.h), so where the heap put the two runs' buffers does not matter either.
  EXPECT_EQ(ReadBytes(straight + "/checkpoint.bin"), ReadBytes(halves + "/checkpoint.bin"));
  EXPECT_EQ(model_io::ReadJsonFile(halves + "/config.json")["resumed"].size(), 1u);
  std::ifstream log(halves + "/log.jsonl");
  int64_t expected = 0;
  for (std::string line; std::getline(log, line); ++expected)
    EXPECT_EQ(nlohmann::json::parse(line)["step"], expected) << "each step once, in order";
  EXPECT_EQ(expected, 4);
}

// The run's checkpoint bytes and its log's records.
std::pair<std::string, std::vector<nlohmann::json>> RunTiny(RunConfig config,
                                                            const std::string& name) {
  const RunInputs inputs = OpenRunInputs(config.data);
  ResolveRunConfig(&config, inputs, {});
  const std::string dir = FreshDir(name);
  TrainingRun(config, inputs, dir).Train();
  std::vector<nlohmann::json> records;
  std::ifstream log(dir + "/log.jsonl");
  for (std::string line; std::getline(log, line);) records.push_back(nlohmann::json::parse(line));
  return {ReadBytes(dir + "/checkpoint.bin"), records};
}

TEST(TrainingRun, DiagnosticsAreLoggedOnTheirStepsAndChangeNoByte) {
  for (const bool invertible : {false, true}) {
    SCOPED_TRACE(invertible ? "invertible backward" : "stored activations");
    RunConfig config = TinyRun();
    config.trainer.model.flow.invertible_backward = invertible;
    const auto [plain, plain_log] = RunTiny(config, "undiagnosed");
    config.diagnose_every = 2;
    const auto [diagnosed, log] = RunTiny(config, "diagnosed");
    // Byte equality: the diagnostics only read (extra reverse passes into copies), so the
    // training is the same computation in both runs; their extra allocations move the heap, which
    // no kernel sees, as every tensor and scratch buffer is 64-byte aligned
    // (graph/aligned_buffer.h).
    EXPECT_TRUE(plain == diagnosed) << "the diagnostics changed the training";
    ASSERT_EQ(log.size(), 4u);
    for (const nlohmann::json& line : log) {
      const int64_t step = line["step"];
      ASSERT_EQ(line.contains("diagnostics"), step % 2 == 0) << line.dump();
      if (step % 2) continue;
      const nlohmann::json& d = line["diagnostics"];
      for (const char* group : {"flow", "heads", "all"})
        for (const auto& [term, norm] : d["grad_norm"][group].items())
          EXPECT_TRUE(norm.is_number() && std::isfinite(norm.get<double>()) && norm > 0)
              << group << " " << term << ": " << norm;
      // The full mode's four terms; L_con has no gradient on a step without pairs (N = 0), and
      // L_ml none on the heads.
      const size_t terms = line["n"] > 0 ? 4 : 3;
      EXPECT_EQ(d["grad_norm"]["all"].size(), terms) << d.dump();
      EXPECT_EQ(d["grad_norm"]["heads"].size(), terms - 1) << d.dump();
      for (const auto& [group, pairs] : d["cosine"].items())
        for (const auto& [pair, c] : pairs.items())
          EXPECT_TRUE(c.is_number() && c >= -1.0 && c <= 1.0) << group << " " << pair << ": " << c;
      EXPECT_EQ(d["cosine"]["all"].size(), terms * (terms - 1) / 2);
      EXPECT_EQ(d["contrastive"]["n"], line["n"]);
    }
  }
}

}  // namespace
}  // namespace flowclas::train
