#include "eval/pixel_metrics.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace flowclas::eval {
namespace {

// Scores 0.8 (inlier), 0.7, 0.5 (anomalies), 0.0 (inlier): the torchmetrics docstring example.
// PR curve (increasing threshold + endpoint): P = [.5, .667, .5, 0, 1], R = [1, 1, .5, 0, 0].
// Stable sort by recall -> (0,0) (0,1) (.5,.5) (1,.5) (1,.667); trapezoid = .375 + .25 = .625.
PixelMetrics HeaderExample() {
  CurveIntegrator curve(2, 2, {});
  curve.Add(0, 1, 0.8f);
  curve.Add(1, 1, 0.7f);
  curve.Add(2, 1, 0.5f);
  curve.Add(2, 2, 0.0f);
  return curve.Finish();
}

TEST(CurveIntegrator, HandComputedExample) {
  const PixelMetrics m = HeaderExample();
  // Trapezoids and ratios of counts 0..2: each value a few correctly rounded double operations
  // from these expressions, within DOUBLE_EQ's 4 ulps on any CPU.
  EXPECT_DOUBLE_EQ(m.auprc, 0.625);
  EXPECT_DOUBLE_EQ(m.ap, 0.5 * 0.5 + 0.5 * (2.0 / 3.0));
  EXPECT_DOUBLE_EQ(m.auroc, 0.5);
  EXPECT_DOUBLE_EQ(m.fpr95, 0.5);
  // F1 = 2PR/(P+R): 0.8 at threshold 0.5 (P 2/3, R 1) beats 0.667 at 0.0.
  EXPECT_NEAR(m.best_f1, 0.8, 1e-9);
  EXPECT_EQ(m.f1_threshold, 0.5f);
  EXPECT_EQ(m.num_points, 4);
  ASSERT_FALSE(m.pr_curve.empty());
  EXPECT_DOUBLE_EQ(m.pr_curve.back().recall, 1.0);
}

TEST(CurveIntegrator, RocWithoutOriginMissesFirstSegment) {
  // Binned mode: no (0, 0) point. A first point at (fpr .5, tpr 1) leaves [0, .5] uncovered.
  CurveIntegrator::Options options;
  options.roc_starts_at_origin = false;
  CurveIntegrator curve(1, 2, options);
  curve.Add(1, 1, 1.0f);
  curve.Add(1, 2, 0.0f);
  EXPECT_DOUBLE_EQ(curve.Finish().auroc, 0.5);
  CurveIntegrator with_origin(1, 2, {});
  with_origin.Add(1, 1, 1.0f);
  with_origin.Add(1, 2, 0.0f);
  EXPECT_DOUBLE_EQ(with_origin.Finish().auroc, 0.5 * 0.5 + 0.5);
}

TEST(CurveIntegrator, FprIsOneWhenTprTargetNeverReached) {
  CurveIntegrator curve(10, 10, {});
  curve.Add(5, 0, 1.0f);
  curve.Add(9, 10, 0.0f);  // TPR 0.9 < 0.95
  EXPECT_DOUBLE_EQ(curve.Finish().fpr95, 1.0);
}

TEST(CurveIntegrator, RejectsOutOfOrderPoints) {
  CurveIntegrator curve(2, 2, {});
  curve.Add(1, 0, 0.5f);
  EXPECT_THROW(curve.Add(2, 0, 0.5f), std::invalid_argument);  // same threshold
  EXPECT_THROW(curve.Add(0, 1, 0.4f), std::invalid_argument);  // tps decreased
  EXPECT_THROW(CurveIntegrator(0, 3, {}), std::invalid_argument);
}

TEST(UndefinedReason, NamesTheMissingClass) {
  EXPECT_EQ(UndefinedReason({3, 4, 0}), "");
  EXPECT_NE(UndefinedReason({0, 4, 1}).find("no anomaly (label 1) pixel"), std::string::npos);
  EXPECT_NE(UndefinedReason({4, 0, 1}).find("no inlier (label 0) pixel"), std::string::npos);
  EXPECT_NE(UndefinedReason({0, 0, 9}).find("neither"), std::string::npos);
}

}  // namespace
}  // namespace flowclas::eval
