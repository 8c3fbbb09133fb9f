#include "eval/score_histogram.h"

#include <gtest/gtest.h>

#include <random>
#include <stdexcept>

#include "eval/rgb_png.h"
#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

TEST(ScoreHistogram, BinsPerClassWithClosedLastBinAndOutOfRange) {
  ScoreHistogramOptions options;
  options.bins = 4;  // [0, .25) [.25, .5) [.5, .75) [.75, 1]
  ScoreHistogram h(options);
  const cv::Mat s = (cv::Mat_<float>(1, 7) << 0.0f, 0.25f, 0.7f, 1.0f, -1.0f, 2.0f, 0.3f);
  const cv::Mat y = (cv::Mat_<uint8_t>(1, 7) << 0, 0, 1, 1, 0, 1, 255);
  h.Add(s, y, "img");
  EXPECT_EQ(h.counts(0), (std::vector<int64_t>{2, 1, 0, 0}));  // 0.0 and -1 (below) in bin 0
  EXPECT_EQ(h.counts(1), (std::vector<int64_t>{0, 0, 1, 2}));  // 1.0 closed, 2.0 above
  EXPECT_EQ(h.below(), 1);
  EXPECT_EQ(h.above(), 1);
  EXPECT_EQ(h.total(0) + h.total(1), 6);  // void skipped
  EXPECT_THROW(h.Add(s, cv::Mat(1, 6, CV_8UC1, cv::Scalar(0)), "img"), std::invalid_argument);
}

TEST(ScoreHistogram, RendersBothDistributions) {
  ScoreHistogram h;
  std::mt19937 rng(4);
  std::gamma_distribution<float> g(2.0f, 1.0f);
  cv::Mat s(200, 200, CV_32FC1);
  cv::Mat y(200, 200, CV_8UC1);
  for (int r = 0; r < 200; ++r) {
    for (int c = 0; c < 200; ++c) {
      const bool anomaly = r < 20;
      const float a = g(rng), b = g(rng);
      const float beta = a / (a + b);  // Beta(2, 2)
      s.at<float>(r, c) = anomaly ? 0.5f + 0.5f * beta : 0.6f * beta * beta;
      y.at<uint8_t>(r, c) = anomaly ? 1 : 0;
    }
  }
  h.Add(s, y, "synthetic");
  const cv::Mat png = RenderScoreHistogram(h, {"Synthetic scores"});
  ASSERT_EQ(png.type(), CV_8UC3);
  // Blue-ish bars on the left half, red-ish bars on the right half of the plot area.
  auto tinted = [&](int x0, int x1, bool blue) {
    int n = 0;
    for (int r = 0; r < png.rows; ++r) {
      for (int c = x0; c < x1; ++c) {
        const cv::Vec3b p = png.at<cv::Vec3b>(r, c);
        n += blue ? (p[2] > p[0] + 40) : (p[0] > p[2] + 40);
      }
    }
    return n;
  };
  EXPECT_GT(tinted(100, 350, true), 2000);
  EXPECT_GT(tinted(450, 760, false), 2000);
  WriteRgbPng(testing::FreshDir("plots") + "/score_histogram.png", png);
}

}  // namespace
}  // namespace flowclas::eval
