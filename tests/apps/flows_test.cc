// Flows other than the official one, end to end through the binaries (--flow, layers/
// flow_spec.h): each trains in every objective mode, records its canonical spec, resumes bit for
// bit after a SIGKILL, evaluates, infers, scores through the public Detector as flowclas_infer
// does, and exports to ONNX or names the layer that has no ONNX mapping. Bad --flow values are
// one-line errors naming the token, and --flow with --blocks is refused unless the named flow
// takes it (a preset's --blocks does not count).
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "data/synthetic_scene.h"
#include "deploy/scoring.h"
#include "flowclas/detector.h"
#include "graph/enum_names.h"
#include "layers/named_flows.h"
#include "model_io/run_folder.h"
#include "tests/apps/train_child.h"
#include "train/mode_spec.h"

namespace flowclas {
namespace {

namespace fs = std::filesystem;
using testing::CommandResult;
using testing::FreshRunDir;
using testing::ReadBytes;

CommandResult RunApp(const std::string& args) {
  return testing::RunCommand(std::string(FLOWCLAS_APPS_DIR) + "/" + args);
}

// Tiny runs: 2 images a step at 64 x 128.
const std::string kTiny =
    " --batch=2 --crop_height=64 --crop_width=128 --loader_threads=0 --proj_dim=8 --log_every=100";

struct FlowCase {
  const char* name;
  const char* flow;
  bool exportable;
  const char* not_exportable;  // the layer flowclas_export names when it is not
};

// One line per flow: the examples, each new layer in at least one of them.
const FlowCase kFlows[] = {
    {"SimpleSubnets", "2x[actnorm, permute, affine_coupling(subnet=simple, clamp=1.5)]", true, ""},
    {"FastFlow", "fastflow", true, ""},
    {"Glow", "glow", true, ""},
    {"InvConvSpline", "4x[actnorm, invconv, spline_coupling(bins=8, bound=3)]", false,
     "spline_coupling"},
};

class Flows : public ::testing::TestWithParam<FlowCase> {
 protected:
  fs::path Dir(const std::string& what) const {
    return FreshRunDir(std::string("flows_") + GetParam().name + "_" + what);
  }
  std::string Flow() const { return std::string(" --flow=\"") + GetParam().flow + "\""; }
};

TEST_P(Flows, TrainsInEveryModeAndRecordsTheCanonicalSpec) {
  for (const auto& entry : EnumNames<train::ObjectiveMode>::kTable) {
    SCOPED_TRACE(entry.name);
    const fs::path run = Dir(std::string("mode_") + entry.name);
    const CommandResult r =
        RunApp("flowclas_train" + kTiny + Flow() + " --steps=2 --mode=" + entry.name +
               " --run_dir=" + run.string());
    ASSERT_EQ(r.exit_code, 0) << r.output;
    const nlohmann::json config = model_io::ReadJsonFile((run / "config.json").string());
    const std::string recorded = config["config"]["model"]["flow"];
    // Canonical: every option written out, and reading it back gives the same text.
    EXPECT_EQ(FlowSpecText(ResolveFlowSpec(recorded)), recorded);
  }
}

TEST_P(Flows, ResumesBitForBitAfterSigkill) {
  const std::string args = kTiny + Flow() + " --steps=6 --checkpoint_every=2";
  const fs::path straight = Dir("straight"), killed = Dir("killed");
  ASSERT_EQ(RunApp("flowclas_train" + args + " --run_dir=" + straight.string()).exit_code, 0);
  // Killed once its first checkpoint is written, then resumed.
  std::vector<std::string> argv = {"--batch=2",
                                   "--crop_height=64",
                                   "--crop_width=128",
                                   "--loader_threads=0",
                                   "--proj_dim=8",
                                   "--log_every=100",
                                   std::string("--flow=") + GetParam().flow,
                                   "--steps=6",
                                   "--checkpoint_every=2",
                                   "--run_dir=" + killed.string()};
  // Writes slowed (2 ms per 4 KiB) so that the run is still going when its first checkpoint lands.
  const testing::TrainChild c = testing::StartTrain(argv, {.slow_write_us = "2000"});
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::minutes(5);
  while (!fs::exists(killed / "checkpoint.bin") && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  kill(c.pid, SIGKILL);
  ASSERT_EQ(testing::WaitTrain(c), -SIGKILL) << "the run ended before it was killed";
  ASSERT_TRUE(fs::exists(killed / "checkpoint.bin"));
  const CommandResult r = RunApp("flowclas_train --resume=" + killed.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // Same machine, same backend, every state bit restored (tests/apps/cli_test.cc says why).
  EXPECT_EQ(ReadBytes(killed / "checkpoint.bin"), ReadBytes(straight / "checkpoint.bin"));
  // The flow is the run's: another one with --resume is refused, and nothing is lost.
  const std::string before = ReadBytes(killed / "checkpoint.bin");
  const CommandResult other =
      RunApp("flowclas_train --flow=\"actnorm\" --resume=" + killed.string());
  EXPECT_EQ(other.exit_code, 1) << other.output;
  EXPECT_NE(other.output.find("--flow=actnorm disagrees with the run"), std::string::npos)
      << other.output;
  EXPECT_EQ(ReadBytes(killed / "checkpoint.bin"), before);
}

TEST_P(Flows, EvaluatesInfersAndScoresThroughTheDetector) {
  const fs::path run = Dir("run");
  CommandResult r =
      RunApp("flowclas_train" + kTiny + Flow() + " --steps=3 --run_dir=" + run.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunApp("flowclas_eval --checkpoint=" + run.string() +
             " --benchmarks=synthetic,size=2,height=64,width=128:test --formula=density");
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_TRUE(fs::exists(run / "eval" / "metrics.json"));
  r = RunApp(
      "flowclas_infer --checkpoint=" + run.string() +
      " --images=synthetic,size=1,height=64,width=128:test --out=" + (run / "scores").string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  // The Detector loads the flow from the checkpoint's spec and scores as flowclas_infer's scorer
  // (bit for bit: the same code on the same checkpoint bits, tests/deploy/detector_test.cc).
  const Detector detector(run.string());
  const deploy::TrainedScorer trained(run.string(), "", ScoreFormula::kOfficial);
  data::SyntheticSceneOptions scene;
  scene.height = 64;
  scene.width = 128;
  const cv::Mat rgb = data::GenerateAnomalyScene(5, scene).image;
  const Detection d = detector.Score(rgb, ColorOrder::kRgb);
  const deploy::ScoredImage expected = trained.scorer().Score(rgb);
  EXPECT_EQ(cv::norm(d.anomaly, expected.scores, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::norm(d.log_likelihood, expected.log_likelihood, cv::NORM_INF), 0.0);
}

TEST_P(Flows, ExportsOrNamesTheLayerWithoutAnOnnxMapping) {
  const fs::path run = Dir("export");
  CommandResult r =
      RunApp("flowclas_train" + kTiny + Flow() + " --steps=2 --run_dir=" + run.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunApp("flowclas_export --checkpoint=" + run.string() +
             " --height=64 --width=128 --out=" + (run / "m.onnx").string());
  if (GetParam().exportable) {
    ASSERT_EQ(r.exit_code, 0) << r.output;
    EXPECT_GT(fs::file_size(run / "m.onnx"), 0u);
  } else {
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_NE(r.output.find(std::string("(") + GetParam().not_exportable + ") is not exportable"),
              std::string::npos)
        << r.output;
    EXPECT_FALSE(fs::exists(run / "m.onnx"));
  }
}

INSTANTIATE_TEST_SUITE_P(Specs, Flows, ::testing::ValuesIn(kFlows),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(FlowFlag, BadFlowsAreOneLineErrorsNamingTheToken) {
  const fs::path runs = FreshRunDir("flows_bad");
  for (const auto& [flow, token] : std::vector<std::pair<std::string, std::string>>{
           {"2x[actnorm, permte]", "\"permte\""},
           {"actnorm(eps=1)", "unknown option \"eps\""},
           {"affine_coupling(clamp=x)", "expected a number"},
           {"2x[actnorm", "(the end)"},
           {"0x[actnorm]", "repeat count"}}) {
    const CommandResult r =
        RunApp("flowclas_train --flow=\"" + flow + "\" --runs_root=" + runs.string());
    EXPECT_EQ(r.exit_code, 1) << r.output;
    EXPECT_EQ(r.output.find("flowclas_train: error: --flow (model.flow): flow \"" + flow + "\""),
              0u)
        << r.output;
    EXPECT_NE(r.output.find(token), std::string::npos) << r.output;
    EXPECT_EQ(r.output.find('\n'), r.output.size() - 1) << "one line: " << r.output;
  }
  EXPECT_FALSE(fs::exists(runs));  // nothing started
}

TEST(FlowFlag, ASpecWithBlocksIsRefusedButNamedFlowsAndPresetsTakeThem) {
  const fs::path runs = FreshRunDir("flows_blocks");
  CommandResult r =
      RunApp("flowclas_train --flow=\"2x[actnorm]\" --blocks=3 --runs_root=" + runs.string());
  EXPECT_EQ(r.exit_code, 1) << r.output;
  EXPECT_NE(r.output.find("--flow=2x[actnorm] and --blocks=3 both given"), std::string::npos)
      << r.output;
  // The synthetic preset sets blocks 8: no conflict, and the spec's own count stands.
  const fs::path run = runs / "spec";
  r = RunApp("flowclas_train" + kTiny +
             " --flow=\"2x[actnorm, permute, affine_coupling]\" "
             "--steps=2 --run_dir=" +
             run.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(model_io::ReadJsonFile((run / "config.json").string())["config"]["model"]["flow"],
            "2x[actnorm, permute, affine_coupling(subnet=residual, clamp=2, clamp_kind=tanh)]");
  // A named flow that takes --blocks.
  const fs::path named = runs / "named";
  r = RunApp("flowclas_train" + kTiny +
             " --flow=official --blocks=2 --clamp=1 --steps=2 "
             "--run_dir=" +
             named.string());
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(model_io::ReadJsonFile((named / "config.json").string())["config"]["model"]["flow"],
            "2x[actnorm, permute, affine_coupling(subnet=residual, clamp=1, clamp_kind=tanh)]");
}

}  // namespace
}  // namespace flowclas
