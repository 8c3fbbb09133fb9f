// The public Detector (include/flowclas/detector.h) on a tiny trained run: the scores are
// flowclas_infer's (deploy::Scorer), BGR and RGB inputs agree, the mask is the threshold's, errors
// are exceptions with the binaries' messages, and several threads scoring on one detector get
// the serial results bit for bit.
#include "flowclas/detector.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <thread>
#include <vector>

#include "data/synthetic_scene.h"
#include "deploy/scoring.h"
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
  const deploy::TrainedScorer trained(testing::TinyTrainedRun(), "", "official");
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

TEST(Detector, ErrorsAreExceptionsWithTheBinariesMessages) {
  try {
    Detector missing("/nonexistent/run");
    FAIL() << "no exception";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/run"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Detector(testing::TinyTrainedRun(), {.formula = "nope"}), std::invalid_argument);
  // A released model in PyTorch's legacy serialization is a torch file, named so, and not taken
  // for one of our archives ("not a FlowCLAS archive").
  const std::string legacy = testing::FixtureDir() + "/official/small_legacy.ckpt";
  try {
    Detector old(legacy, {.encoder = "builtin"});
    FAIL() << "no exception";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(legacy + ": PyTorch's legacy (pre-1.6) serialization"),
              std::string::npos)
        << e.what();
  }
  const Detector detector(testing::TinyTrainedRun());
  EXPECT_THROW(detector.Score(cv::Mat(64, 128, CV_32FC3)), std::invalid_argument);
  EXPECT_THROW(detector.Score(cv::Mat()), std::invalid_argument);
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

}  // namespace
}  // namespace flowclas
