#include "eval/mask_smoothing.h"

#include <gtest/gtest.h>

#include <stdexcept>

#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

cv::Mat Row(std::initializer_list<float> v) {
  cv::Mat m(1, static_cast<int>(v.size()), CV_32FC1);
  int i = 0;
  for (float x : v) m.at<float>(0, i++) = x;
  return m;
}

ScoreMask MaskOf(std::initializer_list<int> on, int width, double iou = 1.0) {
  ScoreMask m;
  m.mask = cv::Mat(1, width, CV_8UC1, cv::Scalar(0));
  for (int i : on) m.mask.at<uint8_t>(0, i) = 255;
  m.predicted_iou = iou;
  return m;
}

TEST(MaskSmoothing, HeaderExampleByHand) {
  // Mask over the first five pixels; pixel 5 is outside every mask.
  cv::Mat s = Row({0.10f, 0.11f, 0.12f, 0.50f, 0.90f, 0.70f});
  SmoothScoresWithMasks({MaskOf({0, 1, 2, 3, 4}, 6)}, &s);
  // Bin 0 = [0.10, 0.14) holds three scores; mean* = (0.10 + 0.11 + 0.12) / 3.
  // Bit equality is the code's promise (eval/mask_smoothing.h: NumPy's arithmetic, operation for
  // operation): a float sum in NumPy's order (in sequence below 8 terms), divided in double and
  // rounded to float; the same correctly rounded operations as this expression on any CPU.
  const float mean = static_cast<float>(static_cast<double>(0.10f + 0.11f + 0.12f) / 3);
  EXPECT_EQ(s.at<float>(0, 0), 0.10f);
  EXPECT_EQ(s.at<float>(0, 1), 0.11f);
  EXPECT_EQ(s.at<float>(0, 2), 0.12f);
  EXPECT_EQ(s.at<float>(0, 3), mean);
  EXPECT_EQ(s.at<float>(0, 4), mean);
  EXPECT_EQ(s.at<float>(0, 5), 0.70f);  // untouched
}

TEST(MaskSmoothing, LaterMasksSeeSmoothedScoresInIouOrder) {
  // A (IoU .9) = pixels 0..3, B (IoU .95) = pixels 2..5. B goes first.
  // B: {0.2, 0.2, 0.2, 1.0} -> edges over [0.2, 1]: bin 0 holds three 0.2s, 1.0 -> 0.2.
  // A then sees {0.0, 0.0, 0.2, 0.2}: bins over [0, 0.2], bin 0 holds the
  // two zeros (first on the tie with the last bin, which also holds two), so 0.2s -> 0.0.
  cv::Mat s = Row({0.0f, 0.0f, 0.2f, 0.2f, 0.2f, 1.0f});
  SmoothScoresWithMasks({MaskOf({0, 1, 2, 3}, 6, 0.90), MaskOf({2, 3, 4, 5}, 6, 0.95)}, &s);
  const cv::Mat expected = Row({0.0f, 0.0f, 0.0f, 0.0f, 0.2f, 0.2f});
  EXPECT_EQ(cv::norm(s, expected, cv::NORM_INF), 0.0) << s;

  // Given order (no IoU sort): A first: {0, 0, .2, .2} -> .2s become 0; then B sees
  // {0, 0, .2, 1.0}: edges over [0, 1], bin 0 = [0, .05) holds two zeros -> .2 and 1.0 -> 0.
  cv::Mat t = Row({0.0f, 0.0f, 0.2f, 0.2f, 0.2f, 1.0f});
  MaskSmoothingOptions given_order;
  given_order.sort_by_iou = false;
  SmoothScoresWithMasks({MaskOf({0, 1, 2, 3}, 6, 0.90), MaskOf({2, 3, 4, 5}, 6, 0.95)}, &t,
                        given_order);
  EXPECT_EQ(cv::norm(t, Row({0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f}), cv::NORM_INF), 0.0) << t;
}

TEST(MaskSmoothing, ConstantMaskAndEmptyModeIntervalChangeNothing) {
  // All equal: every edge is the same value, the half-open mode interval is empty.
  cv::Mat s = Row({0.3f, 0.3f, 0.3f});
  SmoothScoresWithMasks({MaskOf({0, 1, 2}, 3)}, &s);
  EXPECT_EQ(cv::norm(s, Row({0.3f, 0.3f, 0.3f}), cv::NORM_INF), 0.0);
  // Mode = last bin holding only the maximum: [e_19, e_20) excludes it -> no change.
  cv::Mat t = Row({0.0f, 1.0f, 1.0f, 1.0f});
  SmoothScoresWithMasks({MaskOf({0, 1, 2, 3}, 4)}, &t);
  EXPECT_EQ(cv::norm(t, Row({0.0f, 1.0f, 1.0f, 1.0f}), cv::NORM_INF), 0.0);
  cv::Mat u = Row({0.0f, 1.0f});
  SmoothScoresWithMasks({MaskOf({}, 2)}, &u);  // an empty mask is skipped
  EXPECT_EQ(u.at<float>(0, 1), 1.0f);
}

TEST(MaskSmoothing, MatchesOfficialNumpyTorchFixtureBitForBit) {
  const nlohmann::json fixture = ::flowclas::testing::JsonFixture("eval_smoothing.json");
  int cases = 0;
  for (const auto& c : fixture["cases"]) {
    SCOPED_TRACE(c["name"].get<std::string>());
    const int h = c["height"], w = c["width"];
    const std::vector<double> s64 = c["scores"].get<std::vector<double>>();
    const std::vector<double> e64 = c["expect"].get<std::vector<double>>();
    cv::Mat scores(h, w, CV_32FC1);
    cv::Mat expect(h, w, CV_32FC1);
    for (int i = 0; i < h * w; ++i) {
      scores.at<float>(i / w, i % w) = static_cast<float>(s64[i]);
      expect.at<float>(i / w, i % w) = static_cast<float>(e64[i]);
    }
    std::vector<ScoreMask> masks;
    for (size_t k = 0; k < c["masks"].size(); ++k) {
      const std::string bits = c["masks"][k];
      ScoreMask m;
      m.mask = cv::Mat(h, w, CV_8UC1);
      for (int i = 0; i < h * w; ++i) m.mask.at<uint8_t>(i / w, i % w) = bits[i] == '1' ? 1 : 0;
      m.predicted_iou = c["predicted_iou"][k];
      masks.push_back(m);
    }
    const cv::Mat before = scores.clone();
    MaskSmoothingOptions options;
    options.num_bins = fixture["num_bins"];
    SmoothScoresWithMasks(masks, &scores, options);
    EXPECT_EQ(cv::countNonZero(scores != before), c["changed"].get<int>());
    // Bit equality is the code's promise (eval/mask_smoothing.h): the official NumPy/PyTorch
    // float32 arithmetic operation for operation, each correctly rounded on any x86-64 CPU.
    int mismatches = 0;
    for (int i = 0; i < h * w; ++i) {
      mismatches += scores.at<float>(i / w, i % w) != expect.at<float>(i / w, i % w);
    }
    EXPECT_EQ(mismatches, 0);
    ++cases;
  }
  EXPECT_EQ(cases, 3);
}

TEST(MaskSmoothing, NumpyPairwiseSumMatchesNumpy) {
  const nlohmann::json fixture = ::flowclas::testing::JsonFixture("eval_metrics.json");
  for (const auto& c : fixture["pairwise_sums"]) {
    const int64_t n = c["n"];
    std::vector<float> a(n);
    for (int64_t i = 0; i < n; ++i) {
      const uint64_t k =
          (static_cast<uint64_t>(i) * 2654435761ull + static_cast<uint64_t>(n) * 40503ull) %
          (1ull << 24);
      a[i] = static_cast<float>(static_cast<double>(k) / (1 << 24));
    }
    const float sum = NumpyPairwiseSum(a.data(), n);
    // Bit equality is the promise: NumPy's pairwise order, one float addition at a time, each
    // correctly rounded on any CPU (additions only: nothing for the compiler to fuse).
    EXPECT_EQ(sum, static_cast<float>(c["sum"].get<double>())) << "n = " << n;
    EXPECT_EQ(static_cast<float>(static_cast<double>(sum) / n),
              static_cast<float>(c["mean"].get<double>()))
        << "n = " << n;
  }
}

TEST(MaskSmoothing, RegionMapEqualsOneMaskPerRegion) {
  cv::Mat scores(20, 30, CV_32FC1);
  cv::randu(scores, 0, 1);
  cv::Mat regions(20, 30, CV_32SC1);
  for (int r = 0; r < 20; ++r) {
    for (int c = 0; c < 30; ++c)
      regions.at<int>(r, c) = (r < 5 && c < 5) ? -1 : (r / 7) * 5 + c / 8;
  }
  std::vector<ScoreMask> masks;
  for (int id = 0; id < 15; ++id) {
    ScoreMask m;
    m.mask = regions == id;
    masks.push_back(m);
  }
  cv::Mat a = scores.clone();
  cv::Mat b = scores.clone();
  SmoothScoresWithRegions(regions, &a);
  SmoothScoresWithMasks(masks, &b);
  // Bit equality: both collect each region's pixels in the same row-major order and smooth them
  // with the same per-mask code (histogram, mode, NumPy-order mean): one computation per region.
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::countNonZero(a != scores), 0);
  EXPECT_EQ(cv::norm(a(cv::Rect(0, 0, 5, 5)), scores(cv::Rect(0, 0, 5, 5)), cv::NORM_INF), 0.0);
}

TEST(MaskSmoothing, MaskOfWrongSizeNamesItsSource) {
  cv::Mat s(4, 4, CV_32FC1, cv::Scalar(0));
  ScoreMask m;
  m.mask = cv::Mat(4, 5, CV_8UC1, cv::Scalar(1));
  m.source = "masks/0001/003.png";
  try {
    SmoothScoresWithMasks({m}, &s);
    FAIL() << "wrong-size mask accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("masks/0001/003.png"), std::string::npos);
  }
}

}  // namespace
}  // namespace flowclas::eval
