// The public Detector (include/flowclas/detector.h) on a tiny trained run: the scores are
// flowclas_infer's (deploy::Scorer) for each formula, BGR and RGB inputs agree, the mask is the
// threshold's, errors are exceptions naming the file, image or argument at fault and no flag, and
// neither several threads scoring on one detector nor the compute pool's size changes a bit.
#include "flowclas/detector.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <string>
#include <thread>
#include <vector>

#include "data/synthetic_dataset.h"
#include "data/synthetic_scene.h"
#include "deploy/scoring.h"
#include "eval/npy_io.h"
#include "graph/ops/gemm.h"
#include "graph/parallel.h"
#include "model_io/checkpoint.h"
#include "tests/test_data.h"
#include "tests/tiny_run.h"

namespace flowclas {
namespace {

data::SyntheticSceneOptions SceneSize(int height, int width) {
  data::SyntheticSceneOptions o;
  o.height = height;
  o.width = width;
  return o;
}

cv::Mat Bgr(const cv::Mat& rgb) {
  cv::Mat bgr;
  cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
  return bgr;
}

bool Same(const cv::Mat& a, const cv::Mat& b) {
  return a.size() == b.size() && a.type() == b.type() && cv::norm(a, b, cv::NORM_INF) == 0;
}

TEST(Detector, ScoresAsFlowclasInferAtTheImagesOwnSize) {
  const Detector detector(testing::TinyTrainedRun());
  const deploy::TrainedScorer trained(testing::TinyTrainedRun(), "", ScoreFormula::kOfficial);
  // 70 x 130 is not a multiple of the encoder's input multiple: padded, then cropped back.
  const cv::Mat rgb = data::GenerateAnomalyScene(3, SceneSize(70, 130)).image;
  const Detection d = detector.Score(Bgr(rgb));
  const deploy::ScoredImage expected = trained.scorer().Score(rgb);
  // Bit equality: the Detector scores through the same deploy::TrainedScorer code (BGR -> RGB
  // is a channel swap, a copy), on a model loaded from the same checkpoint bits: one computation
  // in one process. Every tensor and scratch buffer is 64-byte aligned (graph/aligned_buffer.h), so
  // the two loaded copies' heap placement does not enter.
  EXPECT_TRUE(Same(d.anomaly, expected.scores));
  EXPECT_TRUE(Same(d.log_likelihood, expected.log_likelihood));
  EXPECT_EQ(d.anomaly.size(), rgb.size());
  EXPECT_TRUE(Same(detector.Score(rgb, ColorOrder::kRgb).anomaly, d.anomaly));
  EXPECT_EQ(detector.encoder_name(), trained.encoder().name());
}

TEST(Detector, MaskIsTheScoreAtTheThreshold) {
  Detector detector(testing::TinyTrainedRun(), {.threshold = 0.25f});
  const cv::Mat bgr = Bgr(data::GenerateAnomalyScene(5, SceneSize(64, 128)).image);
  const Detection d = detector.Score(bgr);
  ASSERT_EQ(d.mask.type(), CV_8UC1);
  EXPECT_TRUE(Same(d.mask, d.anomaly >= 0.25f));
  // At a pixel FPR of 10 % on inlier scenes, about 10 % of their pixels reach the threshold.
  std::vector<cv::Mat> inliers;
  for (uint64_t seed = 0; seed < 3; ++seed)
    inliers.push_back(Bgr(data::GenerateRoadScene(seed, SceneSize(64, 128)).image));
  detector.set_threshold(detector.ThresholdAtFalsePositiveRate(inliers, 0.1));
  double reached = 0;
  for (const cv::Mat& image : inliers)
    reached += cv::countNonZero(detector.Score(image).mask) / (64.0 * 128.0 * inliers.size());
  EXPECT_NEAR(reached, 0.1, 0.01);
}

TEST(Detector, EachFormulaScoresAsTheScorerWithIt) {
  const cv::Mat rgb = data::GenerateAnomalyScene(4, SceneSize(64, 128)).image;
  const Detection official = Detector(testing::TinyTrainedRun()).Score(rgb, ColorOrder::kRgb);
  for (ScoreFormula formula :
       {ScoreFormula::kOfficial, ScoreFormula::kPaper, ScoreFormula::kDensity}) {
    const Detection d =
        Detector(testing::TinyTrainedRun(), {.formula = formula}).Score(rgb, ColorOrder::kRgb);
    const deploy::ScoredImage expected =
        deploy::TrainedScorer(testing::TinyTrainedRun(), "", formula).scorer().Score(rgb);
    const int f = static_cast<int>(formula);
    // Bit equality as in the test above: the same code on the same checkpoint bits.
    EXPECT_TRUE(Same(d.anomaly, expected.scores)) << f;
    EXPECT_TRUE(Same(d.log_likelihood, expected.log_likelihood)) << f;
    // The formula reaches the score (and only the score: log p_Z is the formula's input).
    EXPECT_EQ(Same(d.anomaly, official.anomaly), formula == ScoreFormula::kOfficial) << f;
    EXPECT_TRUE(Same(d.log_likelihood, official.log_likelihood)) << f;
  }
}

// what() of the exception `f` throws (fails the test when it throws none).
template <typename F>
std::string ErrorOf(F f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  ADD_FAILURE() << "no exception";
  return "";
}

TEST(Detector, ErrorsNameTheFileImageOrArgumentAtFaultAndNoFlag) {
  std::vector<std::string> messages;
  auto expect_in = [&messages](const std::string& part, const std::string& message) {
    EXPECT_NE(message.find(part), std::string::npos) << message;
    messages.push_back(message);
  };
  expect_in("/nonexistent/run", ErrorOf([] { Detector("/nonexistent/run"); }));
  expect_in("no run folder or checkpoint file given", ErrorOf([] { Detector(""); }));
  // A released model names no encoder: DetectorOptions::encoder must give one.
  const std::string released = testing::FixtureDir() + "/official/flowclas_tiny.ckpt";
  expect_in(released + ": an official FlowCLAS checkpoint stores no encoder",
            ErrorOf([&] { Detector{released}; }));
  EXPECT_EQ(Detector(released, {.encoder = "builtin"}).encoder_name(), "builtin");
  // A released model in PyTorch's legacy serialization is a torch file, named so, and not taken
  // for one of our archives ("not a FlowCLAS archive").
  const std::string legacy = testing::FixtureDir() + "/official/small_legacy.ckpt";
  expect_in(legacy + ": PyTorch's legacy (pre-1.6) serialization",
            ErrorOf([&] { Detector(legacy, {.encoder = "builtin"}); }));
  const Detector detector(testing::TinyTrainedRun());
  expect_in("Detector::Score: the image is 128 x 64 CV_32FC3, expected a non-empty CV_8UC3",
            ErrorOf([&] { detector.Score(cv::Mat(64, 128, CV_32FC3)); }));
  expect_in("Detector::Score: the image is 0 x 0", ErrorOf([&] { detector.Score(cv::Mat()); }));
  const std::vector<cv::Mat> inliers = {cv::Mat(64, 128, CV_8UC3, cv::Scalar::all(90)),
                                        cv::Mat(64, 128, CV_8UC1)};
  expect_in("inlier image 1 is 128 x 64 CV_8UC1",
            ErrorOf([&] { detector.ThresholdAtFalsePositiveRate(inliers, 0.1); }));
  expect_in("false_positive_rate 1.5",
            ErrorOf([&] { detector.ThresholdAtFalsePositiveRate(inliers, 1.5); }));
  expect_in("no inlier images", ErrorOf([&] { detector.ThresholdAtFalsePositiveRate({}, 0.1); }));
  // Library words: a program embedding the detector has no command line to point at.
  for (const std::string& m : messages) EXPECT_EQ(m.find("--"), std::string::npos) << m;
}

TEST(Detector, ComputeThreadsSizeTheProcessPoolAndChangeNoResult) {
  const Detector detector(testing::TinyTrainedRun());
  const cv::Mat bgr = Bgr(data::GenerateAnomalyScene(6, SceneSize(64, 128)).image);
  SetComputeThreads(1);
  EXPECT_EQ(NumThreads(), 1);
  const Detection one = detector.Score(bgr);
  SetComputeThreads(2);
  EXPECT_EQ(NumThreads(), 2);
  const Detection two = detector.Score(bgr);
  SetComputeThreads(0);  // back to the default for the rest of the process
  if (std::string(GemmBackendName(ActiveGemmBackend())) == "openblas") {
    // OpenBLAS as the float GEMM ($FLOWCLAS_SGEMM=openblas, the sanitizer trees): Conv2d splits
    // an image into row bands by the thread count (graph/ops/conv2d.cc), and OpenBLAS's products
    // over a band of another width round differently in the last bits. So here the promise is
    // float rounding, not bits.
    EXPECT_LT(cv::norm(one.anomaly, two.anomaly, cv::NORM_INF), 1e-5);
    EXPECT_LT(cv::norm(one.log_likelihood, two.log_likelihood, cv::NORM_INF | cv::NORM_RELATIVE),
              1e-5);
    return;
  }
  // Bit equality: with oneDNN's or Eigen's products every kernel gives the same bits for any
  // thread count (graph/parallel.h).
  EXPECT_TRUE(Same(one.anomaly, two.anomaly));
  EXPECT_TRUE(Same(one.log_likelihood, two.log_likelihood));
}

TEST(Detector, ConcurrentScoreCallsGetTheSerialResults) {
  const Detector detector(testing::TinyTrainedRun());
  constexpr int kThreads = 4, kPerThread = 3;
  std::vector<cv::Mat> images;
  std::vector<Detection> serial;
  for (int i = 0; i < kThreads * kPerThread; ++i) {
    images.push_back(
        Bgr(data::GenerateAnomalyScene(100 + i, SceneSize(64 + 8 * (i % 3), 128)).image));
    serial.push_back(detector.Score(images.back()));
  }
  std::vector<Detection> parallel(images.size());
  std::vector<std::thread> threads;
  for (int t = 0; t < kThreads; ++t)
    threads.emplace_back([&, t] {
      for (int i = t; i < kThreads * kPerThread; i += kThreads)
        parallel[i] = detector.Score(images[i]);
    });
  for (std::thread& t : threads) t.join();
  // Bit equality: a Score call on a thread of its own runs its ParallelFors serially while
  // another holds the pool, and the kernels give the same bits for any thread count (the promise
  // of graph/parallel.h and graph/ops/gemm.h, tests/graph/thread_count.h); buffers are 64-byte
  // aligned, so their placement does not enter either.
  for (size_t i = 0; i < images.size(); ++i) {
    EXPECT_TRUE(Same(parallel[i].anomaly, serial[i].anomaly)) << "image " << i;
    EXPECT_TRUE(Same(parallel[i].log_likelihood, serial[i].log_likelihood)) << "image " << i;
    EXPECT_TRUE(Same(parallel[i].mask, serial[i].mask)) << "image " << i;
  }
}

// A checkpoint written before flows were data (tests/reference/make_pre_flow_spec_fixture.sh:
// commit c1288f7, whose architecture has no flow spec) loads as the official flow and scores as
// that commit's flowclas_infer did. To float rounding, not bit for bit: the fixture was scored
// on another machine, whose GEMM kernels may sum in another order.
TEST(Detector, ACheckpointFromBeforeFlowSpecsLoadsAsTheOfficialFlow) {
  const std::string dir = testing::FixtureDir() + "/pre_flow_spec";
  const model_io::LoadedModel loaded = model_io::LoadModel(dir + "/checkpoint.bin");
  EXPECT_EQ(loaded.model->flow().spec_text(),
            "2x[actnorm, permute, affine_coupling(subnet=residual, clamp=2, clamp_kind=tanh)]");
  EXPECT_TRUE(loaded.model->options().flow.spec.empty());
  const Detector detector(dir + "/checkpoint.bin");
  const cv::Mat rgb = data::SyntheticDataset({.split = data::SyntheticSplit::kTest}).Get(0).image;
  const cv::Mat ll = detector.Score(rgb, ColorOrder::kRgb).log_likelihood;
  const cv::Mat expected = eval::ReadNpy(dir + "/synthetic_test_0_loglik.npy");
  ASSERT_EQ(ll.size(), expected.size());
  double scale = 0;
  for (int i = 0; i < expected.rows * expected.cols; ++i)
    scale = std::max(scale, std::abs(1.0 * expected.ptr<float>()[i]));
  EXPECT_LT(cv::norm(ll, expected, cv::NORM_INF), 1e-5 * scale);
}

}  // namespace
}  // namespace flowclas
