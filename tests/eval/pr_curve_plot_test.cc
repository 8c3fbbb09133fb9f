#include "eval/pr_curve_plot.h"

#include <gtest/gtest.h>

#include <random>

#include "eval/exact_metrics.h"
#include "eval/rgb_png.h"
#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

PixelMetrics Synthetic(float separation, int seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> noise(0, 1);
  ExactMetrics metrics;
  std::vector<float> s(40000);
  std::vector<uint8_t> y(40000);
  for (size_t i = 0; i < s.size(); ++i) {
    y[i] = i % 20 == 0 ? 1 : 0;
    s[i] = 1 / (1 + std::exp(-(noise(rng) + (y[i] ? separation : -separation))));
  }
  metrics.Add(s.data(), y.data(), 40000);
  return metrics.Compute();
}

int CountColor(const cv::Mat& img, const cv::Vec3b& color) {
  int n = 0;
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) n += img.at<cv::Vec3b>(r, c) == color;
  }
  return n;
}

TEST(PrCurvePlot, DrawsEachSeriesAndWritesPng) {
  const PixelMetrics good = Synthetic(2.0f, 1);
  const PixelMetrics weak = Synthetic(0.7f, 2);
  const cv::Mat png = RenderPrCurves({{"separation 2.0", good}, {"separation 0.7", weak}});
  ASSERT_EQ(png.size(), cv::Size(800, 640));
  EXPECT_GT(CountColor(png, cv::Vec3b(31, 119, 180)), 300);  // first series (blue)
  EXPECT_GT(CountColor(png, cv::Vec3b(255, 127, 14)), 300);  // second series (orange)
  // The better model's curve lies above: at recall 0.5 its precision is higher.
  EXPECT_GT(good.auprc, weak.auprc);
  const std::string path = testing::FreshDir("plots") + "/pr_curve.png";
  WriteRgbPng(path, png);
  EXPECT_TRUE(std::filesystem::file_size(path) > 1000);
}

TEST(PrCurvePlot, UndefinedSeriesIsListedNotDrawn) {
  PixelMetrics undefined;
  undefined.problem = "undefined: no anomaly (label 1) pixel";
  const cv::Mat png = RenderPrCurve(undefined, "empty");
  EXPECT_LT(CountColor(png, cv::Vec3b(31, 119, 180)), 200);  // only the legend swatch
}

}  // namespace
}  // namespace flowclas::eval
