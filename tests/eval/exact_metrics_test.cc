#include "eval/exact_metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>

#include "eval/binned_metrics.h"
#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

constexpr double kTol = 1e-12;

// Runs every case of the fixture in `mode` through the matching accumulator.
template <typename Metrics>
void CheckFixtureCases(const std::string& mode, int* checked) {
  const nlohmann::json fixture = ::flowclas::testing::JsonFixture("eval_metrics.json");
  for (const auto& c : fixture["cases"]) {
    if (c["mode"] != mode) continue;
    SCOPED_TRACE(c["name"].get<std::string>());
    Metrics metrics;
    int64_t anomaly = 0, inlier = 0, void_px = 0;
    for (const auto& image : c["images"]) {
      const std::vector<double> s64 = image["scores"].get<std::vector<double>>();
      const std::vector<int> y32 = image["labels"].get<std::vector<int>>();
      std::vector<float> s(s64.begin(), s64.end());
      std::vector<uint8_t> y(y32.begin(), y32.end());
      for (uint8_t v : y) (v == 1 ? anomaly : v == 0 ? inlier : void_px)++;
      // As a 1-row image, to go through the cv::Mat path.
      metrics.Add(cv::Mat(1, static_cast<int>(s.size()), CV_32FC1, s.data()),
                  cv::Mat(1, static_cast<int>(y.size()), CV_8UC1, y.data()),
                  c["name"].get<std::string>());
    }
    const PixelMetrics m = metrics.Compute();
    EXPECT_EQ(m.counts.anomaly, anomaly);
    EXPECT_EQ(m.counts.inlier, inlier);
    EXPECT_EQ(m.counts.void_pixels, void_px);
    EXPECT_EQ(m.mode, mode);
    if (c.contains("problem")) {
      EXPECT_FALSE(m.defined());
      EXPECT_NE(m.problem.find(c["problem"].get<std::string>()), std::string::npos) << m.problem;
    } else {
      ASSERT_TRUE(m.defined()) << m.problem;
      const auto& e = c["expect"];
      EXPECT_NEAR(m.auprc, e["auprc"].get<double>(), kTol);
      EXPECT_NEAR(m.ap, e["ap"].get<double>(), kTol);
      EXPECT_NEAR(m.auroc, e["auroc"].get<double>(), kTol);
      EXPECT_NEAR(m.fpr95, e["fpr95"].get<double>(), kTol);
      EXPECT_NEAR(m.best_f1, e["best_f1"].get<double>(), kTol);
      EXPECT_EQ(m.f1_threshold, static_cast<float>(e["f1_threshold"].get<double>()));
      EXPECT_EQ(m.num_points, e["num_points"].get<int64_t>());
      if (c.contains("images_mapped")) {
        EXPECT_NE(m.note.find(std::to_string(c["images_mapped"].get<int>()) + " of"),
                  std::string::npos);
      }
    }
    ++*checked;
  }
}

TEST(ExactMetrics, MatchesScikitLearnFixture) {
  int checked = 0;
  CheckFixtureCases<ExactMetrics>("exact", &checked);
  EXPECT_EQ(checked, 7);  // 6 defined + the no-anomaly case
}

TEST(BinnedMetrics, MatchesTorchmetricsBinnedFixture) {
  int checked = 0;
  CheckFixtureCases<BinnedMetrics>("binned", &checked);
  EXPECT_EQ(checked, 3);  // 2 defined + the no-inlier case
}

TEST(ExactMetrics, SortKeyOrdersFloatsAndTiesSignedZeros) {
  const float values[] = {-std::numeric_limits<float>::infinity(),
                          -3.5f,
                          -1e-30f,
                          -0.0f,
                          0.0f,
                          1e-30f,
                          0.25f,
                          1.0f,
                          7e20f,
                          std::numeric_limits<float>::infinity()};
  for (size_t i = 0; i + 1 < std::size(values); ++i) {
    if (values[i] == values[i + 1]) {
      EXPECT_EQ(FloatSortKey(values[i]), FloatSortKey(values[i + 1]));
    } else {
      EXPECT_LT(FloatSortKey(values[i]), FloatSortKey(values[i + 1])) << values[i];
    }
    EXPECT_EQ(FloatFromSortKey(FloatSortKey(values[i])), values[i]);
  }
}

TEST(ExactMetrics, IdenticalScoresFormOneThreshold) {
  ExactMetrics metrics;
  const float s[] = {0.5f, 0.5f, 0.5f, 0.5f};
  const uint8_t y[] = {1, 0, 1, 0};
  metrics.Add(s, y, 4);
  const PixelMetrics m = metrics.Compute();
  EXPECT_EQ(m.num_points, 1);
  // One point (R 1, P .5) plus the (0, 1) endpoint: trapezoid (1 + .5) / 2. Ratios of small
  // counts and halves: exact in double.
  EXPECT_DOUBLE_EQ(m.auprc, 0.75);
  EXPECT_DOUBLE_EQ(m.ap, 0.5);
  EXPECT_DOUBLE_EQ(m.auroc, 0.5);
  EXPECT_DOUBLE_EQ(m.fpr95, 1.0);
}

TEST(ExactMetrics, AccumulatesAcrossImagesLikeOneBigImage) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(0, 1);
  std::vector<float> s(3000);
  std::vector<uint8_t> y(3000);
  for (size_t i = 0; i < s.size(); ++i) {
    y[i] = u(rng) < 0.1f ? 1 : (u(rng) < 0.05f ? 255 : 0);
    s[i] = std::round((u(rng) + 0.3f * (y[i] == 1)) * 64) / 64;
  }
  ExactMetrics whole;
  whole.Add(s.data(), y.data(), 3000);
  ExactMetrics parts;
  for (int k = 0; k < 3; ++k) parts.Add(s.data() + 1000 * k, y.data() + 1000 * k, 1000);
  const PixelMetrics a = whole.Compute();
  const PixelMetrics b = parts.Compute();
  // Bit equality: Add only stores the scores' keys; Compute radix-sorts all of them and forms the
  // curve from integer counts per distinct score, so its arithmetic does not depend on how the
  // pixels were split into images.
  EXPECT_EQ(a.auprc, b.auprc);
  EXPECT_EQ(a.ap, b.ap);
  EXPECT_EQ(a.auroc, b.auroc);
  EXPECT_EQ(a.fpr95, b.fpr95);
  EXPECT_EQ(a.counts.valid(), b.counts.valid());
  EXPECT_GT(a.auprc, 0.3);
  // Compute sorted in place; Add keeps working and Compute again is still right.
  parts.Add(s.data(), y.data(), 0);
  EXPECT_EQ(parts.Compute().auprc, a.auprc);
  EXPECT_EQ(whole.StoredBytes() >= static_cast<int64_t>(4 * a.counts.valid()), true);
}

TEST(ExactMetrics, ErrorsNameTheImage) {
  ExactMetrics metrics;
  cv::Mat s(3, 3, CV_32FC1, cv::Scalar(0.1));
  cv::Mat y(3, 3, CV_8UC1, cv::Scalar(2));
  try {
    metrics.Add(s, y, "road_anomaly/17");
    FAIL() << "label 2 accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("road_anomaly/17: label value 2"), std::string::npos);
  }
  EXPECT_THROW(metrics.Add(s, cv::Mat(3, 4, CV_8UC1, cv::Scalar(0)), "x"), std::invalid_argument);
  EXPECT_EQ(metrics.counts().valid(), 0);  // nothing from the rejected images was kept
}

}  // namespace
}  // namespace flowclas::eval
