#include "eval/binned_metrics.h"

#include <gtest/gtest.h>

#include <cmath>

#include "eval/exact_metrics.h"
#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

// The fixture-driven comparison of both modes lives in exact_metrics_test.cc.

TEST(BinnedMetrics, ThresholdGridIsTorchLinspaceBitForBit) {
  const nlohmann::json fixture = ::flowclas::testing::JsonFixture("eval_metrics.json");
  const std::vector<double> expected = fixture["thresholds"].get<std::vector<double>>();
  const std::vector<float> grid = TorchLinspace01(5000);
  ASSERT_EQ(grid.size(), expected.size());
  // Bit equality is the code's promise: torch's own float operations, in torch's order
  // (eval/binned_metrics.cc), each correctly rounded on any x86-64 CPU.
  int mismatches = 0;
  for (size_t i = 0; i < grid.size(); ++i) mismatches += grid[i] != static_cast<float>(expected[i]);
  EXPECT_EQ(mismatches, 0);
  EXPECT_EQ(grid.front(), 0.0f);
  EXPECT_EQ(grid.back(), 1.0f);
}

TEST(BinnedMetrics, ScoreOnAThresholdCountsAtThatThreshold) {
  BinnedMetricsOptions options;
  options.num_thresholds = 5;  // 0, .25, .5, .75, 1
  BinnedMetrics metrics(options);
  const float s[] = {0.5f, 0.25f, 1.0f, 0.0f};
  const uint8_t y[] = {1, 0, 1, 0};
  metrics.Add(s, y, 4);
  const PixelMetrics m = metrics.Compute();
  // score >= 0.5: both anomalies and no inlier -> FPR95 = 0; AUROC 1 on a perfect ranking.
  // Ratios and trapezoids of counts 0..2: exact in double.
  EXPECT_DOUBLE_EQ(m.fpr95, 0.0);
  EXPECT_DOUBLE_EQ(m.auroc, 1.0);
  EXPECT_DOUBLE_EQ(m.ap, 1.0);
  EXPECT_EQ(m.num_points, 5);
}

TEST(BinnedMetrics, MapsOnlyImagesOutsideTheUnitInterval) {
  BinnedMetrics metrics;
  const float in_range[] = {0.0f, 0.3f, 1.0f};
  const float logits[] = {-2.0f, 0.3f, 4.0f};
  const uint8_t y[] = {0, 0, 1};
  metrics.Add(in_range, y, 3);
  metrics.Add(logits, y, 3);
  EXPECT_EQ(metrics.images(), 2);
  EXPECT_EQ(metrics.images_mapped(), 1);
  EXPECT_NE(metrics.Compute().note.find("1 of 2 images"), std::string::npos);
  // The map fixes 0 and 1 and is monotone: (sigmoid(0) - 0.5) is 0 exactly, and at 1 the
  // quotient is one double of itself, 1 exactly; FLOAT_EQ's 4 ulps are slack.
  EXPECT_FLOAT_EQ(ShiftedSigmoid(0.0f), 0.0f);
  EXPECT_FLOAT_EQ(ShiftedSigmoid(1.0f), 1.0f);
  EXPECT_LT(ShiftedSigmoid(-2.0f), 0.0f);
  EXPECT_GT(ShiftedSigmoid(4.0f), 1.0f);
}

TEST(BinnedMetrics, CloseToExactOnFineScores) {
  // 5000 bins on scores spread over [0, 1]: the binned numbers approach the exact ones.
  std::vector<float> s(20000);
  std::vector<uint8_t> y(20000);
  for (size_t i = 0; i < s.size(); ++i) {
    y[i] = (i % 7 == 0) ? 1 : 0;
    const double u = std::fmod(i * 0.6180339887, 1.0);
    s[i] = static_cast<float>(y[i] ? 0.3 + 0.7 * u : 0.8 * u * u);
  }
  BinnedMetrics binned;
  binned.Add(s.data(), y.data(), 20000);
  ExactMetrics exact;
  exact.Add(s.data(), y.data(), 20000);
  const PixelMetrics b = binned.Compute();
  const PixelMetrics e = exact.Compute();
  EXPECT_NEAR(b.auprc, e.auprc, 2e-3);
  EXPECT_NEAR(b.ap, e.ap, 2e-3);
  EXPECT_NEAR(b.auroc, e.auroc, 1e-3);
  EXPECT_NEAR(b.fpr95, e.fpr95, 2e-3);
}

}  // namespace
}  // namespace flowclas::eval
