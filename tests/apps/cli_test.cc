// The flowclas_* binaries on bad input (one-line error naming the problem, non-zero exit, nothing
// already written lost), on a resumed run (its saved settings, bit-for-bit the same checkpoint)
// and asked for --help (their own flags first, grouped by topic); a released FlowCLAS checkpoint
// (a Lightning file, here the small fixture of tests/reference/make_official_checkpoint_fixtures.py)
// is scored with the encoder given on the command line.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <nlohmann/json.hpp>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "graph/ops/conv2d.h"
#include "tests/apps/train_child.h"
#include "tests/temp_path.h"

namespace {

namespace fs = std::filesystem;

using Result = flowclas::testing::CommandResult;
using flowclas::testing::ReadBytes;

Result RunApp(const std::string& args) {
  return flowclas::testing::RunCommand(std::string(FLOWCLAS_APPS_DIR) + "/" + args);
}

// A tiny, fast training configuration.
const std::string kTiny =
    " --steps=4 --blocks=1 --batch=2 --crop_height=64 --crop_width=128 --loader_threads=0"
    " --checkpoint_every=2 --proj_dim=8";

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::flowclas::testing::UniqueTempPath(
        "cli_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  fs::path dir_;
};

TEST_F(Cli, UnknownFlagValuesAreOneLineErrors) {
  for (const std::string& args : {std::string("flowclas_train --mode=nonsense"),
                                  std::string("flowclas_train --subnet=wide"),
                                  std::string("flowclas_train --preset=imagenet"),
                                  std::string("flowclas_train --lr=-1"),
                                  std::string("flowclas_train --bucket_mib=0")}) {
    const Result r = RunApp(args + " --runs_root=" + Path("runs"));
    EXPECT_EQ(r.exit_code, 1) << args << "\n" << r.output;
    EXPECT_NE(r.output.find("flowclas_train: error: --"), std::string::npos) << r.output;
  }
  EXPECT_FALSE(fs::exists(Path("runs")));  // nothing started
}

TEST_F(Cli, MissingDatasetAndCheckpointNameThePath) {
  Result r = RunApp("flowclas_train --data=cityscapes:" + Path("nowhere") + " --runs_root=" + Path("runs"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(Path("nowhere")), std::string::npos) << r.output;
  r = RunApp("flowclas_eval --checkpoint=" + Path("missing.bin"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(Path("missing.bin")), std::string::npos) << r.output;
  r = RunApp("flowclas_infer --checkpoint=" + Path("missing.bin") + " --images=" + Path("x.png"));
  EXPECT_EQ(r.exit_code, 1);
}

TEST_F(Cli, ResumedRunEqualsTheStraightRun) {
  Result r = RunApp("flowclas_train" + kTiny + " --run_dir=" + Path("straight"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Stopped after 2 of the 4 steps (as an interruption would: checkpoint, clean exit), resumed.
  r = RunApp("flowclas_train" + kTiny + " --stop_after=2 --run_dir=" + Path("resumed"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("stopped at step 2"), std::string::npos) << r.output;
  // --resume alone: the run's own settings, not the flag defaults.
  r = RunApp("flowclas_train --resume=" + Path("resumed"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Byte equality across three processes: the resume restores every state bit; each process
  // picks the same GEMM backend (same machine, same environment), the thread count does not
  // matter (graph/parallel.h), and every buffer is 64-byte aligned (graph/aligned_buffer.h), so
  // neither does where each process's heap put it.
  EXPECT_EQ(ReadBytes(Path("straight/checkpoint.bin")), ReadBytes(Path("resumed/checkpoint.bin")));
  // Every step logged once, across the two invocations.
  std::ifstream log(Path("resumed/log.jsonl"));
  int lines = 0;
  for (std::string line; std::getline(log, line);) ++lines;
  EXPECT_EQ(lines, 4);
}

TEST_F(Cli, ResumeMayExtendTheRunButNotChangeIt) {
  Result r = RunApp("flowclas_train" + kTiny + " --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string before = ReadBytes(Path("run/checkpoint.bin"));
  for (const std::string flag : {"--blocks=2", "--mode=baseline", "--crop_width=64", "--seed=3"}) {
    r = RunApp("flowclas_train " + flag + " --resume=" + Path("run"));
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find("flowclas_train: error: " + flag + " disagrees with the run"),
              std::string::npos)
        << r.output;
  }
  EXPECT_EQ(ReadBytes(Path("run/checkpoint.bin")), before);
  // Repeating a setting as it was is fine; so are the step count, threads and logging.
  r = RunApp("flowclas_train --blocks=1 --steps=6 --threads=1 --log_every=1 --resume=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("step 6/6"), std::string::npos) << r.output;
}

TEST_F(Cli, CorruptSavedConfigurationIsNamed) {
  Result r = RunApp("flowclas_train" + kTiny + " --stop_after=2 --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  std::string config = ReadBytes(Path("run/config.json"));
  const std::string from = "\"clamp_kind\": \"tanh\"";
  // The saved configuration (after the record of the command's flags).
  ASSERT_NE(config.rfind(from), config.find(from)) << config;
  config.replace(config.rfind(from), from.size(), "\"clamp_kind\": \"tanh2\"");
  std::ofstream(Path("run/config.json")) << config;
  r = RunApp("flowclas_train --resume=" + Path("run"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("config.json: model.clamp_kind: unknown value 'tanh2' (valid: tanh, "
                          "tanh_scaled)"),
            std::string::npos)
      << r.output;
}

TEST_F(Cli, HelpOpensWithTheBinarysOwnFlagsByTopic) {
  struct App {
    std::string name, first_topic, own_flag;
  };
  for (const App& app : {App{"flowclas_train", "presets", "crop_height"},
                         App{"flowclas_eval", "input", "benchmarks"},
                         App{"flowclas_infer", "input", "images"},
                         App{"flowclas_export", "input", "chain_encoder"}}) {
    const Result short_help = RunApp(app.name + " --helpshort");
    EXPECT_EQ(short_help.exit_code, 0) << short_help.output;
    EXPECT_EQ(short_help.output.rfind(app.name + ": ", 0), 0u) << short_help.output;
    EXPECT_NE(short_help.output.find("\n" + app.first_topic + ":\n  --"), std::string::npos);
    EXPECT_NE(short_help.output.find("--" + app.own_flag + " ("), std::string::npos);
    EXPECT_EQ(short_help.output.find("--flagfile"), std::string::npos) << "library flags stay out";
    const Result help = RunApp(app.name + " --help");
    EXPECT_EQ(help.exit_code, 0);
    EXPECT_EQ(help.output.rfind(short_help.output, 0), 0u) << "--help opens with --helpshort's text";
    // Then the libraries' flags: gflags' own in every binary (glog's too where it is linked).
    EXPECT_NE(help.output.find("\nlibrary flags (logging, flag parsing):\n"), std::string::npos);
    EXPECT_NE(help.output.find("--flagfile ("), std::string::npos);
  }
  const Result train = RunApp("flowclas_train --helpshort");
  for (const char* topic : {"data", "model", "objective", "optimisation", "run"})
    EXPECT_NE(train.output.find("\n" + std::string(topic) + ":\n"), std::string::npos) << topic;
}

TEST_F(Cli, BadCheckpointsAreRefusedAndLoseNothing) {
  Result r = RunApp("flowclas_train" + kTiny + " --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string before = ReadBytes(Path("run/checkpoint.bin"));
  // A checkpoint of another architecture in the run folder: refused by the Trainer.
  r = RunApp("flowclas_train" + kTiny + " --blocks=2 --run_dir=" + Path("other"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  fs::copy_file(Path("other/checkpoint.bin"), Path("run/foreign.bin"));
  r = RunApp("flowclas_train --resume=" + Path("run/foreign.bin"));
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("another configuration"), std::string::npos) << r.output;
  EXPECT_EQ(ReadBytes(Path("run/checkpoint.bin")), before);

  fs::copy_file(Path("run/checkpoint.bin"), Path("truncated.bin"));
  fs::resize_file(Path("truncated.bin"), fs::file_size(Path("truncated.bin")) / 2);
  r = RunApp("flowclas_eval --checkpoint=" + Path("truncated.bin"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("truncated.bin"), std::string::npos) << r.output;
  r = RunApp("flowclas_infer --checkpoint=" + Path("run") + " --encoder=mobilenet_v1_0.75_imagenet"
          " --images=" + Path("x.png"));
  EXPECT_EQ(r.exit_code, 1);
}

TEST_F(Cli, InferWritesScoresAndHeatmaps) {
  Result r = RunApp("flowclas_train" + kTiny + " --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  fs::create_directories(Path("empty"));
  r = RunApp("flowclas_infer --checkpoint=" + Path("run") + " --images=" + Path("empty"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("no image files"), std::string::npos) << r.output;
  r = RunApp("flowclas_infer --checkpoint=" + Path("run") +
          " --images=synthetic,size=2,height=64,width=128:test --smooth --out=" + Path("scores"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  int npy = 0, png = 0;
  for (const auto& e : fs::directory_iterator(Path("scores"))) {
    npy += e.path().extension() == ".npy";
    png += e.path().extension() == ".png";
  }
  EXPECT_EQ(npy, 4);  // score + log-likelihood per image
  EXPECT_EQ(png, 2);
}

TEST_F(Cli, ExportWritesAnOnnxFileAndNamesBadInput) {
  Result r = RunApp("flowclas_export --checkpoint=" + Path("missing.bin") + " --out=" + Path("m.onnx"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find(Path("missing.bin")), std::string::npos) << r.output;
  r = RunApp("flowclas_train" + kTiny + " --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunApp("flowclas_export --checkpoint=" + Path("run"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--out is required"), std::string::npos) << r.output;
  r = RunApp("flowclas_export --checkpoint=" + Path("run") + " --height=64 --width=128 --out=" +
             Path("m.onnx"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("score 1 x 1 x 64 x 128"), std::string::npos) << r.output;
  EXPECT_GT(fs::file_size(Path("m.onnx")), 0u);
}

TEST_F(Cli, EvalWritesTheReport) {
  Result r = RunApp("flowclas_train" + kTiny + " --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunApp("flowclas_eval --checkpoint=" + Path("run") +
          " --benchmarks=synthetic,size=3,height=64,width=128:test --examples=1 --write_masks");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* f : {"metrics.json", "metrics.md", "pr_curves.png", "threshold.json",
                        "synthetic_histogram.png"})
    EXPECT_TRUE(fs::exists(Path(std::string("run/eval/") + f))) << f;
  EXPECT_NE(r.output.find("| synthetic"), std::string::npos) << r.output;
  r = RunApp("flowclas_eval --checkpoint=" + Path("run") + " --mode=streaming");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--mode"), std::string::npos);
}

TEST_F(Cli, SyntheticPresetDropsTheInputNormAndTheDensityScoreEvaluates) {
  // The preset's --input_norm=none is recorded (model and command); a flag given wins over it,
  // and the official LayerNorm is then left out of the record, as in every run before the field.
  Result r = RunApp("flowclas_train" + kTiny + " --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(ReadBytes(Path("run/config.json")).find("\"input_norm\": \"none\""), std::string::npos);
  r = RunApp("flowclas_train" + kTiny + " --input_norm=layernorm --run_dir=" + Path("ln"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string ln = ReadBytes(Path("ln/config.json"));
  EXPECT_NE(ln.find("\"input_norm\": \"layernorm\""), std::string::npos);  // the command's flags
  EXPECT_EQ(ln.find("\"input_norm\": \"none\""), std::string::npos);
  r = RunApp("flowclas_eval --checkpoint=" + Path("run") + " --formula=density --out=" +
             Path("ev") + " --benchmarks=synthetic,size=2,height=64,width=128:test --examples=0");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("| synthetic"), std::string::npos) << r.output;
  r = RunApp("flowclas_train" + kTiny + " --input_norm=batchnorm --run_dir=" + Path("bad"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--input_norm"), std::string::npos) << r.output;
}

TEST_F(Cli, CpuPresetSetsTheCpuBudgetAndGivenFlagsWin) {
  // The preset's step budget is recorded; the command's own flags (the tiny run's, the encoder)
  // win over it. The heads' warm-up is 50 steps, or the first quarter of a shorter run, also
  // when --epochs sets the length.
  const auto config_of = [&](const std::string& flags, const std::string& run) {
    const Result r = RunApp("flowclas_train --preset=cpu --encoder=builtin --data=synthetic:train" +
                            kTiny + flags + " --run_dir=" + Path(run));
    EXPECT_EQ(r.exit_code, 0) << r.output;
    return ReadBytes(Path(run + "/config.json"));
  };
  const std::string config = config_of("", "run");
  for (const char* expected :
       {"\"preset\": \"cpu\"", "\"lr\": \"0.0001\"", "\"alpha\": \"2.0000000000000002e-05\"",
        "\"encoder\": \"builtin\"", "\"blocks\": \"1\"", "\"steps\": \"4\"",
        "\"nll\": \"official\"", "\"head_lr_scale\": \"10\"", "\"head_warmup_steps\": 1,"})
    EXPECT_NE(config.find(expected), std::string::npos) << expected << "\n" << config;
  // The baseline has no heads, so no warm-up; a given warm-up wins.
  const std::string baseline = config_of(" --mode=baseline", "baseline");
  EXPECT_NE(baseline.find("\"head_warmup\": \"0\""), std::string::npos) << baseline;
  const std::string given = config_of(" --head_warmup=2", "given");
  EXPECT_NE(given.find("\"head_warmup_steps\": 2,"), std::string::npos) << given;
  // A length from --epochs (1 epoch of 8 scenes in batches of 2) gets the warm-up of its steps.
  const std::string epochs =
      config_of(" --steps=0 --epochs=1 --data=synthetic,size=8:train", "epochs");
  EXPECT_NE(epochs.find("\"total_steps\": 4,"), std::string::npos) << epochs;
  EXPECT_NE(epochs.find("\"head_warmup_steps\": 1,"), std::string::npos) << epochs;
  EXPECT_NE(epochs.find("\"head_warmup\": \"1\""), std::string::npos) << epochs;
}

TEST_F(Cli, HeadWarmupIsRecordedAndMustLeaveFlowSteps) {
  Result r = RunApp("flowclas_train --data=synthetic:train" + kTiny +
                    " --head_warmup=2 --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string config = ReadBytes(Path("run/config.json"));
  EXPECT_NE(config.find("\"head_warmup_steps\": 2,"), std::string::npos) << config;
  r = RunApp("flowclas_train --data=synthetic:train" + kTiny +
             " --head_warmup=4 --run_dir=" + Path("run2"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("error: --head_warmup (optimisation.head_warmup_steps): must be below "
                          "optimisation.total_steps (4), got 4"),
            std::string::npos)
      << r.output;
  EXPECT_FALSE(fs::exists(Path("run2"))) << "refused before the run folder is made";
}

TEST_F(Cli, PrecisionIsPrintedRecordedAndFixedOnResume) {
  // bf16 where the CPU has AVX512-BF16 kernels; elsewhere the run says so and goes on in f32.
  Result r = RunApp("flowclas_train --data=synthetic:train" + kTiny +
                    " --precision=bf16 --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  if (flowclas::Bf16ConvolutionsSupported()) {
    EXPECT_NE(r.output.find("convolutions in bf16, 3x3 on onednn "), std::string::npos) << r.output;
  } else {
    EXPECT_NE(r.output.find("--precision=bf16: no bf16 convolutions on this machine"),
              std::string::npos)
        << r.output;
    EXPECT_NE(r.output.find("convolutions in f32"), std::string::npos) << r.output;
  }
  const std::string config = ReadBytes(Path("run/config.json"));
  EXPECT_NE(config.find("\"precision\": \"bf16\""), std::string::npos) << config;
  r = RunApp("flowclas_train --resume=" + Path("run") + " --steps=5 --precision=f32");
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--precision=f32 disagrees with the run"), std::string::npos) << r.output;
  r = RunApp("flowclas_train --resume=" + Path("run") + " --steps=5");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  if (flowclas::Bf16ConvolutionsSupported()) {
    EXPECT_NE(r.output.find("convolutions in bf16"), std::string::npos) << r.output;
  }
  r = RunApp("flowclas_train --data=synthetic:train" + kTiny +
             " --precision=fp8 --run_dir=" + Path("run2"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("--precision: run.precision: unknown value 'fp8' (valid: f32, bf16)"),
            std::string::npos)
      << r.output;
}

TEST_F(Cli, SettingsOutOfRangeAreRefusedNamingTheFlag) {
  // Each of these counts steps with 0 for off; a negative one is an error before anything is read
  // or written, naming the flag and the setting it sets (--stop_after is this invocation's).
  for (const std::string expected :
       {"--head_warmup (optimisation.head_warmup_steps): must be >= 0, got -1",
        "--seg_fade_start (optimisation.segmentation_fade_start): must be >= 0, got -1",
        "--diagnose_every (run.diagnose_every): must be >= 0, got -1",
        "--stop_after: must be >= 0, got -1"}) {
    const std::string flag = expected.substr(0, expected.find_first_of(" :"));
    const Result r = RunApp("flowclas_train --data=synthetic:train" + kTiny + " " + flag +
                            "=-1 --run_dir=" + Path("negative"));
    EXPECT_EQ(r.exit_code, 1) << flag;
    EXPECT_NE(r.output.find("flowclas_train: error: " + expected), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(Path("negative"))) << flag;
  }
  for (const std::string expected : {"--tau (objective.tau): must be > 0, got 0",
                                     "--warmup (optimisation.warmup_fraction): must be in (0, 1), "
                                     "got 1"}) {
    const std::string flag = expected.substr(0, expected.find(' '));
    const std::string value = expected.substr(expected.rfind(' ') + 1);
    const Result r =
        RunApp("flowclas_train" + kTiny + " " + flag + "=" + value + " --run_dir=" + Path("bad"));
    EXPECT_EQ(r.exit_code, 1) << flag;
    EXPECT_NE(r.output.find("flowclas_train: error: " + expected), std::string::npos) << r.output;
    EXPECT_FALSE(fs::exists(Path("bad"))) << flag;
  }
}

TEST_F(Cli, TrainHelpListsThePresetsAndWhatResumeAllowsFromTheirTables) {
  const Result r = RunApp("flowclas_train --helpshort");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const char* expected :
       {"\n      synthetic: the built-in scenes", "--blocks=8", "--lr=0.0001 --head_lr_scale=10",
        "--head_warmup=50 (at most a quarter of the steps", "--epochs=50",
        "data.loader.mix.vflip_probability=0.5", "\n      custom: ",
        "only --loader_threads, --steps, --epochs, --checkpoint_every, --log_every, "
        "--diagnose_every and --threads may change"})
    EXPECT_NE(r.output.find(expected), std::string::npos) << expected << "\n" << r.output;
}

TEST_F(Cli, SegmentationFadeIsRecordedAndLoggedAndNeedsSegmentationTerms) {
  // A fade from step 1 of 4: the scale is in the configuration and on every log line, 0 at the
  // last step; a mode without the segmentation terms refuses it.
  Result r = RunApp("flowclas_train --data=synthetic:train" + kTiny +
                    " --seg_fade_start=1 --run_dir=" + Path("run"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::string config = ReadBytes(Path("run/config.json"));
  EXPECT_NE(config.find("\"segmentation_fade_start\": 1"), std::string::npos) << config;
  std::istringstream log(ReadBytes(Path("run/log.jsonl")));
  std::vector<double> scales;
  for (std::string line; std::getline(log, line);)
    scales.push_back(nlohmann::json::parse(line).at("seg_scale").get<double>());
  ASSERT_EQ(scales.size(), 4u);
  EXPECT_EQ(scales[0], 1.0);
  EXPECT_EQ(scales[1], 1.0);
  EXPECT_NEAR(scales[2], 0.5, 1e-12);
  EXPECT_EQ(scales[3], 0.0);
  r = RunApp("flowclas_train --data=synthetic:train --mode=baseline" + kTiny +
             " --seg_fade_start=1 --run_dir=" + Path("baseline"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("mode baseline has no segmentation terms to fade"), std::string::npos)
      << r.output;
}

TEST_F(Cli, EvalScoresAReleasedCheckpointWithTheGivenEncoder) {
  // C = 34, the builtin encoder's channels.
  const std::string ckpt = std::string(FLOWCLAS_FIXTURE_DIR) + "/official/flowclas_tiny.ckpt";
  const std::string bench = " --benchmarks=synthetic,size=2,height=64,width=128:test";
  Result r = RunApp("flowclas_eval --checkpoint=" + ckpt + bench + " --out=" + Path("eval"));
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.output.find("stores no encoder; an encoder spec is required"), std::string::npos)
      << r.output;
  r = RunApp("flowclas_eval --checkpoint=" + ckpt + " --encoder=builtin" + bench +
             " --out=" + Path("eval"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(Path("eval/metrics.json")));
  EXPECT_NE(r.output.find("| synthetic"), std::string::npos) << r.output;
}

}  // namespace
