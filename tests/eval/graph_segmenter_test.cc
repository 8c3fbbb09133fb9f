#include "eval/graph_segmenter.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace flowclas::eval {
namespace {

// Two flat colour halves with mild noise: the segmenter must split them at the boundary.
cv::Mat TwoHalves() {
  cv::Mat img(60, 80, CV_8UC3);
  cv::RNG rng(5);
  for (int r = 0; r < img.rows; ++r) {
    for (int c = 0; c < img.cols; ++c) {
      const cv::Vec3b base = c < 40 ? cv::Vec3b(40, 120, 40) : cv::Vec3b(200, 60, 160);
      for (int k = 0; k < 3; ++k)
        img.at<cv::Vec3b>(r, c)[k] = cv::saturate_cast<uint8_t>(base[k] + rng.uniform(-6, 7));
    }
  }
  return img;
}

TEST(GraphSegmenter, SplitsColourRegions) {
  const cv::Mat regions = SegmentClassAgnostic(TwoHalves());
  ASSERT_EQ(regions.type(), CV_32SC1);
  ASSERT_EQ(regions.size(), cv::Size(80, 60));
  // Each half is (mostly) one region and the two halves differ.
  const int left = regions.at<int>(30, 10);
  const int right = regions.at<int>(30, 70);
  EXPECT_NE(left, right);
  EXPECT_GT(cv::countNonZero(regions.colRange(0, 38) == left), 0.95 * 60 * 38);
  EXPECT_GT(cv::countNonZero(regions.colRange(42, 80) == right), 0.95 * 60 * 38);
}

TEST(GraphSegmenter, DefaultSmoothingFlattensScoresPerSegment) {
  const cv::Mat image = TwoHalves();
  cv::Mat scores(60, 80, CV_32FC1);
  cv::RNG rng(9);
  for (int r = 0; r < 60; ++r) {
    for (int c = 0; c < 80; ++c) {
      // Mostly 0.1 on the left / 0.8 on the right, with a few higher speckles. (Speckles *below*
      // the bulk would leave it unchanged: the bulk would sit in the closed last bin at the
      // maximum, and the mean is taken over the half-open bin, which then is empty.)
      const bool speckle = rng.uniform(0, 20) == 0;
      scores.at<float>(r, c) = c < 40 ? (speckle ? 0.5f : 0.1f) : (speckle ? 0.95f : 0.8f);
    }
  }
  SmoothScoresFromMasksOrSegments("", image, &scores);
  // Speckles become the mode bin's mean (a float sum of many 0.1s: equal to 1e-6, not bitwise).
  const cv::Mat left = cv::abs(scores.colRange(2, 38) - 0.1f) > 1e-6f;
  const cv::Mat right = cv::abs(scores.colRange(42, 78) - 0.8f) > 1e-6f;
  EXPECT_EQ(cv::countNonZero(left), 0);
  EXPECT_EQ(cv::countNonZero(right), 0);
  EXPECT_THROW(SegmentClassAgnostic(cv::Mat()), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas::eval
