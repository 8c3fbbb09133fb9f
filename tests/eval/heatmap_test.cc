#include "eval/heatmap.h"

#include <gtest/gtest.h>

#include <stdexcept>

namespace flowclas::eval {
namespace {

TEST(Heatmap, ColormapEndsVoidAndOutline) {
  const cv::Mat image(40, 40, CV_8UC3, cv::Scalar(100, 100, 100));
  cv::Mat scores(40, 40, CV_32FC1, cv::Scalar(0));
  scores.colRange(20, 40).setTo(1.0f);
  cv::Mat labels(40, 40, CV_8UC1, cv::Scalar(0));
  labels.rowRange(0, 5).setTo(255);
  labels(cv::Rect(25, 20, 10, 10)).setTo(1);
  HeatmapOptions options;
  options.alpha = 1.0;  // pure colormap where not void
  const cv::Mat out = RenderHeatmapOverlay(image, scores, labels, options);
  ASSERT_EQ(out.type(), CV_8UC3);
  // INFERNO: black-ish at 0, pale yellow at 1 (RGB).
  const cv::Vec3b low = out.at<cv::Vec3b>(30, 5);
  const cv::Vec3b high = out.at<cv::Vec3b>(30, 22);
  EXPECT_LT(low[0] + low[1] + low[2], 30);
  EXPECT_GT(high[0], 200);
  EXPECT_GT(high[1], 200);
  EXPECT_GT(high[0], high[2]);  // yellow: red and green over blue
  // Void: (image + gray) / 2 = (100 + 128) / 2 = 114 or its hatch at half.
  const cv::Vec3b v = out.at<cv::Vec3b>(2, 5);
  EXPECT_TRUE(v == cv::Vec3b(114, 114, 114) || v == cv::Vec3b(57, 57, 57)) << v;
  // The anomaly outline is drawn in cyan on the region's border.
  EXPECT_EQ(out.at<cv::Vec3b>(20, 30), cv::Vec3b(0, 255, 255));
  EXPECT_NE(out.at<cv::Vec3b>(25, 30), cv::Vec3b(0, 255, 255));  // interior keeps the heat colour
}

TEST(Heatmap, AutomaticRangeAndSizeErrors) {
  const cv::Mat image(10, 10, CV_8UC3, cv::Scalar(0, 0, 0));
  cv::Mat scores(10, 10, CV_32FC1, cv::Scalar(-5));
  scores.at<float>(0, 0) = 5;
  HeatmapOptions options;
  options.lo = options.hi = 0;  // automatic
  options.alpha = 1.0;
  const cv::Mat out = RenderHeatmapOverlay(image, scores, cv::Mat(), options);
  EXPECT_GT(out.at<cv::Vec3b>(0, 0)[0], 200);  // the max maps to the top of the colormap
  EXPECT_LT(out.at<cv::Vec3b>(5, 5)[0], 10);   // the min to the bottom
  EXPECT_THROW(RenderHeatmapOverlay(image, cv::Mat(9, 10, CV_32FC1), cv::Mat()),
               std::invalid_argument);
  EXPECT_THROW(RenderHeatmapOverlay(image, scores, cv::Mat(10, 9, CV_8UC1)), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas::eval
