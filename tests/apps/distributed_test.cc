// flowclas_train and flowclas_eval under mpirun on localhost (docs/distributed.md): N = 2 ranks
// against one process on the same global batch, resuming across N, all ranks identical after
// every step, one rank's error ending both, a batch the ranks cannot share, and evaluation on
// N = 2 writing the same files as on N = 1, the per-term gradient diagnostics of N = 2 those of
// N = 1, the log of N = 2 naming the whole batch and summing the ranks' contrastive sets.
// Skipped, with the reason, when the build has no MPI or mpirun is not on the PATH.
//
// Tolerance: the N = 2 and N = 1 parameters agree to |a - b| <= 1e-6 + 1e-5 |b| after 5 steps
// (max measured: see docs/distributed.md). They differ by float rounding only: the gradients are
// sums in another order, the synchronised BatchNorm adds the ranks' partial sums. The comparison
// runs with lovasz_weight = 0: Lovasz-Softmax is each rank's own, averaged over the ranks as DDP
// does, not the whole batch's (train/data_parallel.h); L_ml and L_ce (and through L_ce the
// synchronised BatchNorm's backward) are the whole batch's.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <thread>
#include <vector>

#include "data/dataset_spec.h"
#include "data/train_loader.h"
#include "dist/process_group.h"
#include "encoders/encoder_factory.h"
#include "graph/archive.h"
#include "losses/info_nce.h"
#include "losses/labels.h"
#include "tests/apps/train_child.h"
#include "tests/temp_path.h"
#include "train/diagnostics.h"
#include "train/training_run.h"

namespace {

namespace fs = std::filesystem;

using Result = flowclas::testing::CommandResult;
using flowclas::testing::Mpirun;
using flowclas::testing::RunCommand;

const std::string kTrain = std::string(FLOWCLAS_APPS_DIR) + "/flowclas_train";

// flowclas_train on `ranks` processes (a plain process for 1).
Result Train(int ranks, const std::string& args) {
  if (ranks == 1) return RunCommand(kTrain + " " + args);
  return RunCommand(Mpirun(ranks) + " " + kTrain + " " + args);
}

// Small and fast; mode segmentation with its synchronised BatchNorm, NLL + CE (see the top).
const std::string kSeg =
    "--steps=5 --blocks=1 --batch=4 --crop_height=64 --crop_width=128 --loader_threads=0 "
    "--threads=1 --mode=segmentation --lovasz_weight=0 --lr=1e-3 --warmup=0.5";

// The largest |a - b| / (1e-6 + 1e-5 |b|) over every float tensor of the two checkpoints' models
// (parameters, BatchNorm running statistics); <= 1 passes. Except the bias of the segmentation
// head's first conv, which feeds a BatchNorm in training: its gradient is 0 in exact arithmetic
// (the batch mean removes it), so what it gets is rounding noise, which AdamW's g / sqrt(v)
// turns into steps of about lr either way; N = 1 and N = 2 round differently, and it drifts apart
// by up to lr per step while nothing downstream depends on it. It and the BatchNorm's running
// mean, which adds it, are held to |a - b| <= 5 steps x lr (1e-3) instead. `where` names the
// worst entry of each kind.
double WorstDifference(const std::string& a_path, const std::string& b_path, std::string* where) {
  const flowclas::Archive a = flowclas::Archive::Load(a_path), b = flowclas::Archive::Load(b_path);
  double worst = 0, worst_of[2] = {0, 0};
  std::string where_of[2];
  int compared = 0;
  for (const std::string& name : b.Names()) {
    if (name.rfind("model.", 0) != 0) continue;
    const bool drifts = name == "model.seg.conv1.bias" || name == "model.seg.bn.running_mean";
    flowclas::Tensor<float> tb;
    try {
      tb = b.GetTensor<float>(name);
    } catch (const std::exception&) {
      continue;  // not a float tensor (flags, counts)
    }
    const flowclas::Tensor<float> ta = a.GetTensor<float>(name, tb.shape());
    ++compared;
    for (int64_t i = 0; i < tb.numel(); ++i) {
      const double d = std::fabs(double(ta[i]) - tb[i]) /
                       (drifts ? 5e-3 : 1e-6 + 1e-5 * std::fabs(tb[i]));
      worst = std::max(worst, d);
      if (d > worst_of[drifts]) {
        worst_of[drifts] = d;
        where_of[drifts] = std::to_string(d) + " of the tolerance at " + name + "[" +
                           std::to_string(i) + "] " + std::to_string(ta[i]) + " vs " +
                           std::to_string(tb[i]);
      }
    }
  }
  EXPECT_GT(compared, 10) << "no float tensors compared in " << b_path;
  *where = "rounding: " + where_of[0] + "; drifting bias: " + where_of[1];
  return worst;
}

// The records of a run's log.jsonl, one per step.
std::vector<nlohmann::json> LogRecords(const std::string& run_dir) {
  std::vector<nlohmann::json> records;
  std::ifstream log(run_dir + "/log.jsonl");
  for (std::string line; std::getline(log, line);) records.push_back(nlohmann::json::parse(line));
  return records;
}

class Distributed : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!flowclas::dist::ProcessGroup::BuiltWithMpi())
      GTEST_SKIP() << "built without MPI (install libopenmpi-dev and configure again)";
    if (std::system("command -v mpirun > /dev/null 2>&1") != 0)
      GTEST_SKIP() << "mpirun is not on the PATH (install openmpi-bin)";
    dir_ = ::flowclas::testing::UniqueTempPath(
        "dist_" + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  std::string Path(const std::string& name) const { return (dir_ / name).string(); }
  void ExpectClose(const std::string& a, const std::string& b) {
    std::string where;
    const double worst = WorstDifference(Path(a + "/checkpoint.bin"), Path(b + "/checkpoint.bin"), &where);
    std::printf("%s vs %s: worst %s\n", a.c_str(), b.c_str(), where.c_str());
    EXPECT_LE(worst, 1.0) << where;
  }
  fs::path dir_;
};

TEST_F(Distributed, TwoRanksTrainAsOneProcessWithTheWholeBatch) {
  Result r = Train(1, kSeg + " --run_dir=" + Path("n1"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = Train(2, kSeg + " --run_dir=" + Path("n2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("data parallel over 2 ranks"), std::string::npos) << r.output;
  ExpectClose("n2", "n1");
  // Rank 0 alone logs: one line per step.
  std::ifstream log(Path("n2/log.jsonl"));
  int lines = 0;
  for (std::string line; std::getline(log, line);) ++lines;
  EXPECT_EQ(lines, 5);
}

TEST_F(Distributed, AHeadWarmupOnTwoRanksTrainsAsOneProcess) {
  // Steps 0-1 train the segmentation head alone; at step 2 the flow's gradients appear, which the
  // gradient reducer expected none of (its buckets are then redone, from the final gradients).
  const std::string args = kSeg + " --head_warmup=2 --bucket_mib=0.01 --run_dir=";
  Result r = Train(1, args + Path("n1"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = Train(2, args + Path("n2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ExpectClose("n2", "n1");
}

TEST_F(Distributed, ModeFullKeepsEveryRankBitIdenticalAfterEveryStep) {
  // --check_sync_every=1: the ranks compare their parameters' bits after every step and stop
  // with an error when they differ. 10 KiB buckets: the model's gradients in several, which the
  // trainer starts during the backward from the second step on (the log says how many).
  const Result r = Train(2,
                         "--steps=4 --blocks=1 --batch=4 --crop_height=64 --crop_width=128 "
                         "--loader_threads=0 --threads=1 --proj_dim=8 --check_sync_every=1 "
                         "--bucket_mib=0.01 --run_dir=" + Path("full"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(r.output.find("differ"), std::string::npos) << r.output;
  const std::string log = flowclas::testing::ReadBytes(Path("full/log.jsonl"));
  const nlohmann::json last = nlohmann::json::parse(log.substr(log.rfind('\n', log.size() - 2) + 1));
  EXPECT_EQ(last["step"], 3);
  EXPECT_GT(last["sync_buckets"].get<int>(), 1) << last.dump();
  EXPECT_GT(last["sync_early"].get<int>(), 0) << last.dump();
  EXPECT_GE(last["sync_comm_s"].get<double>(), last["sync_wait_s"].get<double>()) << last.dump();
}

TEST_F(Distributed, ResumesAcrossRankCounts) {
  // 2 -> 1: three steps on two ranks, the rest on one, against five steps on one.
  ASSERT_EQ(Train(1, kSeg + " --run_dir=" + Path("n1")).exit_code, 0);
  Result r = Train(2, kSeg + " --stop_after=3 --run_dir=" + Path("two_one"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = Train(1, "--resume=" + Path("two_one"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ExpectClose("two_one", "n1");
  // 1 -> 2, against five steps on two ranks.
  ASSERT_EQ(Train(2, kSeg + " --run_dir=" + Path("n2")).exit_code, 0);
  r = Train(1, kSeg + " --stop_after=3 --run_dir=" + Path("one_two"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = Train(2, "--resume=" + Path("one_two"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  ExpectClose("one_two", "n2");
}

TEST_F(Distributed, AnErrorOnOneRankEndsEveryRank) {
  // A folder set of 4 images, one of them corrupt; batch 2 on 2 ranks: step 0 reads two images,
  // step 1 the other two. The corrupt one is sample 3, rank 1's slot of step 1, read after the
  // checkpoint of step 1 (--checkpoint_every=1) has been written.
  const fs::path set = dir_ / "set";
  fs::create_directories(set / "images");
  fs::create_directories(set / "labels");
  std::ofstream(set / "dataset.json") << R"({"kind": "semantic", "num_classes": 3})";
  for (int i = 0; i < 4; ++i) {
    cv::Mat image(128, 256, CV_8UC3, cv::Scalar(40 * i, 100, 200 - 40 * i));
    cv::Mat labels(128, 256, CV_8UC1, cv::Scalar(i % 3));
    cv::rectangle(labels, {10, 10, 50, 50}, cv::Scalar((i + 1) % 3), -1);
    const std::string name = "img" + std::to_string(i);
    cv::imwrite((set / "images" / (name + ".png")).string(), image);
    cv::imwrite((set / "labels" / (name + ".png")).string(), labels);
  }
  flowclas::data::TrainLoaderOptions order;
  order.batch_size = 2;
  order.num_threads = 0;
  const flowclas::data::TrainLoader loader(flowclas::data::OpenDataset("folder:" + set.string()),
                                           flowclas::data::OpenOutlierBank("synthetic"),
                                           flowclas::encoders::OpenEncoder("builtin"), order);
  const std::string corrupt =
      (set / "images" / ("img" + std::to_string(loader.InlierIndex(3)) + ".png")).string();
  std::ofstream(corrupt, std::ios::binary | std::ios::trunc) << "\x89PNG\r\n\x1a\n not a png";
  const std::string args =
      "--data=folder:" + set.string() + " --steps=4 --blocks=1 --batch=2 --crop_height=64 "
      "--crop_width=128 --loader_threads=0 --threads=1 --proj_dim=8 --checkpoint_every=1 "
      "--run_dir=" + Path("run");
  const Result r = Train(2, args);
  std::printf("both ranks ended after %.1f s\n", r.seconds);
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_LT(r.seconds, 30) << r.output;
  EXPECT_NE(r.output.find("flowclas_train: error (rank 1 of 2):"), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(corrupt), std::string::npos) << r.output;
  // The checkpoint of step 1 is whole and says so.
  const flowclas::Archive checkpoint = flowclas::Archive::Load(Path("run/checkpoint.bin"));
  EXPECT_EQ(checkpoint.GetInts("step").at(0), 1);
}

TEST_F(Distributed, SigtermToMpirunStopsEveryRankWithOneCheckpoint) {
  // Open MPI 4.1's mpirun, on SIGTERM, sends every rank SIGCONT at once, SIGTERM T seconds later
  // and SIGKILL T seconds after that (T = odls_base_sigkill_timeout, 1 by default; 10 here, room
  // for the step in progress and the checkpoint on a loaded machine or in the ASan tree). flowclas_train takes
  // SIGTERM as SIGINT: the ranks agree to stop after the step in progress, rank 0 writes the
  // checkpoint (--checkpoint_every is beyond the run: it is the only one) and they exit.
  const std::string run = Path("term"), err = Path("term.err");
  const std::string cmd = "exec " + Mpirun(2) + " --mca odls_base_sigkill_timeout 10 " + kTrain +
                          " " + kSeg + " --steps=1000 --log_every=1 --checkpoint_every=100000 " +
                          "--run_dir=" + run + " > " + err + " 2>&1";
  const flowclas::testing::TrainChild mpirun{fork()};
  if (mpirun.pid == 0) {
    execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  auto logged = [&] {
    std::ifstream log(run + "/log.jsonl");
    int lines = 0;
    for (std::string line; std::getline(log, line);) ++lines;
    return lines;
  };
  for (int i = 0; i < 1200 && logged() < 3; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_GE(logged(), 3) << flowclas::testing::ReadBytes(err);
  kill(mpirun.pid, SIGTERM);
  const auto sent = std::chrono::steady_clock::now();
  const int code = flowclas::testing::WaitTrainAtMost(mpirun, std::chrono::seconds(60));
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - sent).count();
  const std::string said = flowclas::testing::ReadBytes(err);
  std::printf("mpirun ended %.1f s after SIGTERM with %d\n", seconds, code);
  ASSERT_NE(code, flowclas::testing::kHung) << said;
  // Rank 0's last words (mpirun holds the ranks' output while it waits, and passes it on at the
  // end): the step it stopped after, which the checkpoint and the log agree with.
  const std::string stopped = "flowclas_train: interrupted at step ";
  const size_t at = said.find(stopped);
  ASSERT_NE(at, std::string::npos) << said;
  const int64_t step = std::stoll(said.substr(at + stopped.size()));
  EXPECT_EQ(said.find("error"), std::string::npos) << said;
  const flowclas::Archive checkpoint = flowclas::Archive::Load(run + "/checkpoint.bin");
  EXPECT_EQ(checkpoint.GetInts("step").at(0), step);
  EXPECT_EQ(logged(), step);
  // mpirun's own status after a signal (the ranks exited 0: a rank that does not is reported).
  EXPECT_EQ(said.find("non-zero status"), std::string::npos) << said;
  EXPECT_EQ(code, 1) << said;
}

TEST_F(Distributed, EvaluationOnTwoRanksWritesWhatOneProcessWrites) {
  ASSERT_EQ(Train(1, kSeg + " --run_dir=" + Path("run")).exit_code, 0);
  // 7 frames: the last round leaves rank 1 without one.
  const std::string eval = std::string(FLOWCLAS_APPS_DIR) + "/flowclas_eval --checkpoint=" +
                           Path("run") + " --benchmarks=synthetic,size=7:test --examples=2 " +
                           "--threads=1 --out=";
  Result r = RunCommand(eval + Path("e1"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  r = RunCommand(Mpirun(2) + " " + eval + Path("e2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  for (const std::string file : {"metrics.json", "metrics.md", "threshold.json", "pr_curves.png",
                                 "synthetic_histogram.png"}) {
    EXPECT_FALSE(flowclas::testing::ReadBytes(Path("e1/" + file)).empty()) << file;
    EXPECT_EQ(flowclas::testing::ReadBytes(Path("e1/" + file)),
              flowclas::testing::ReadBytes(Path("e2/" + file)))
        << file;
  }
}

TEST_F(Distributed, TheLogOfTwoRanksNamesTheWholeBatchAndSumsTheirContrastiveSets) {
  // Mode full, global batch 4: the log line of N = 2 lists the four samples as one process's
  // does, and its "n" (and the diagnostics' contrastive sizes) are the sums over the ranks of the
  // sets each rank draws from its own two images, recomputed here from the loader's shards (N
  // depends on the labels only, not on the draw).
  const std::string args = "--steps=3 --blocks=1 --batch=4 --crop_height=64 --crop_width=128 "
                           "--loader_threads=0 --threads=1 --proj_dim=8 --diagnose_every=1 "
                           "--run_dir=";
  ASSERT_EQ(Train(1, args + Path("n1")).exit_code, 0);
  const Result r = Train(2, args + Path("n2"));
  ASSERT_EQ(r.exit_code, 0) << r.output;
  const std::vector<nlohmann::json> one = LogRecords(Path("n1")), two = LogRecords(Path("n2"));
  ASSERT_EQ(one.size(), 3u);
  ASSERT_EQ(two.size(), 3u);

  const flowclas::train::RunConfig config = flowclas::train::LoadRunConfig(Path("n2"));
  const flowclas::train::RunInputs inputs = flowclas::train::OpenRunInputs(config.data);
  const int64_t max_views = config.trainer.objective.contrastive.max_views;
  auto loader = [&](int shard, int shards) {
    flowclas::data::TrainLoaderOptions options = config.data.loader;
    options.num_threads = 0;
    options.shard = shard;
    options.shards = shards;
    return std::make_unique<flowclas::data::TrainLoader>(inputs.inliers, inputs.outliers,
                                                         inputs.encoder, options);
  };
  const auto whole_batch = loader(0, 1), rank0 = loader(0, 2), rank1 = loader(1, 2);
  auto sets_of = [&](flowclas::data::TrainLoader& loader) {
    const flowclas::data::TrainBatch b = loader.Next();
    const int64_t h = b.features_mix.dim(2), w = b.features_mix.dim(3);
    std::mt19937_64 rng(0);
    const flowclas::ContrastiveSets sets = flowclas::SampleContrastiveSets(
        flowclas::DownsampleLabels(b.labels_mix, h, w, flowclas::NearestMode::kNearest),
        flowclas::DownsampleLabels(b.labels_out, h, w, flowclas::NearestMode::kNearest),
        max_views, &rng);
    return flowclas::train::ContrastiveSizesOf(sets.n(), sets.uses_background());
  };
  bool rank1_counted = false;
  for (size_t s = 0; s < 3; ++s) {
    SCOPED_TRACE("step " + std::to_string(s));
    EXPECT_EQ(two[s]["batch"].size(), 4u) << two[s].dump();
    EXPECT_EQ(two[s]["batch"], one[s]["batch"]);
    const flowclas::train::ContrastiveSizes whole = sets_of(*whole_batch), r0 = sets_of(*rank0),
                                            r1 = sets_of(*rank1);
    EXPECT_EQ(one[s]["n"], whole.n);  // the recomputation is the trainer's
    EXPECT_EQ(two[s]["n"], r0.n + r1.n);
    const nlohmann::json& sizes = two[s]["diagnostics"]["contrastive"];
    EXPECT_EQ(sizes["n"], r0.n + r1.n) << sizes.dump();
    EXPECT_EQ(sizes["anchors"], r0.anchors + r1.anchors);
    EXPECT_EQ(sizes["contrast"], r0.contrast + r1.contrast);
    EXPECT_EQ(sizes["positives"], r0.positives + r1.positives);
    EXPECT_EQ(sizes["negatives"], r0.negatives + r1.negatives);
    rank1_counted |= r1.n > 0;
  }
  EXPECT_TRUE(rank1_counted) << "rank 1 drew no set at any step: the test would not see it counted";
}

TEST_F(Distributed, TheGlobalBatchMustSplitEvenly) {
  const Result r = Train(2, "--steps=2 --blocks=1 --batch=3 --crop_height=64 --crop_width=128 "
                            "--loader_threads=0 --run_dir=" + Path("odd"));
  EXPECT_NE(r.exit_code, 0) << r.output;
  EXPECT_NE(r.output.find("--batch (data.loader.batch_size): must be divisible by the 2 ranks that "
                          "share it, got 3"),
            std::string::npos)
      << r.output;
}

}  // namespace

TEST_F(Distributed, DiagnosticsOnTwoRanksAreTheWholeBatchsGradients) {
  // Each term's gradient is averaged over the ranks as the step's is, so N = 2 reports what one
  // process with the whole batch does (mode segmentation: L_ml and L_ce; L_Lovasz at weight 0 is
  // left out).
  std::vector<nlohmann::json> logs[2];
  for (int ranks : {1, 2}) {
    const std::string dir = Path("n" + std::to_string(ranks));
    const Result r = Train(ranks, kSeg + " --diagnose_every=2 --run_dir=" + dir);
    ASSERT_EQ(r.exit_code, 0) << r.output;
    for (const nlohmann::json& record : LogRecords(dir))
      if (record.contains("diagnostics")) logs[ranks - 1].push_back(record["diagnostics"]);
  }
  ASSERT_EQ(logs[0].size(), 3u);  // steps 0, 2, 4
  ASSERT_EQ(logs[1].size(), 3u);
  for (size_t i = 0; i < 3; ++i) {
    const nlohmann::json &one = logs[0][i], &two = logs[1][i];
    EXPECT_EQ(two["grad_norm"]["all"].size(), 2u) << two.dump();
    for (const char* group : {"flow", "heads", "all"})
      for (const auto& [term, norm] : one["grad_norm"][group].items())
        EXPECT_NEAR(two["grad_norm"][group][term].get<double>(), norm.get<double>(),
                    1e-3 * norm.get<double>())
            << "step " << 2 * i << " " << group << " " << term;
    EXPECT_NEAR(two["cosine"]["flow"]["ml/ce"].get<double>(),
                one["cosine"]["flow"]["ml/ce"].get<double>(), 1e-3);
  }
}
