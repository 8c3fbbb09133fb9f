#include "eval/pixel_labels.h"

#include <gtest/gtest.h>

#include <cmath>
#include <stdexcept>

namespace flowclas::eval {
namespace {

TEST(PixelLabels, CountsEachClass) {
  const uint8_t y[] = {0, 1, 255, 1, 0, 0};
  const PixelCounts c = CountPixels(y, 6);
  EXPECT_EQ(c.anomaly, 2);
  EXPECT_EQ(c.inlier, 3);
  EXPECT_EQ(c.void_pixels, 1);
  EXPECT_EQ(c.valid(), 5);
}

TEST(PixelLabels, UnknownLabelNamesValueAndPosition) {
  cv::Mat s(2, 3, CV_32FC1, cv::Scalar(0.5));
  cv::Mat y(2, 3, CV_8UC1, cv::Scalar(0));
  y.at<uint8_t>(1, 2) = 7;
  try {
    CheckScoresAndLabels(s, y, "fs/0001.png");
    FAIL() << "label 7 accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("fs/0001.png"), std::string::npos) << msg;
    EXPECT_NE(msg.find("label value 7"), std::string::npos) << msg;
    EXPECT_NE(msg.find("x 2, y 1"), std::string::npos) << msg;
  }
}

TEST(PixelLabels, SizeMismatchNamesBothSizes) {
  cv::Mat s(4, 5, CV_32FC1, cv::Scalar(0));
  cv::Mat y(4, 6, CV_8UC1, cv::Scalar(0));
  try {
    CheckScoresAndLabels(s, y, "frame_3");
    FAIL() << "size mismatch accepted";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("frame_3: score map is 5x4 but its label map is 6x4"), std::string::npos)
        << msg;
  }
}

TEST(PixelLabels, NanScoreRejectedOnlyOnValidPixels) {
  cv::Mat s(1, 2, CV_32FC1, cv::Scalar(0));
  s.at<float>(0, 1) = NAN;
  cv::Mat y = (cv::Mat_<uint8_t>(1, 2) << 0, 255);
  EXPECT_NO_THROW(CheckScoresAndLabels(s, y, "a"));  // NaN on a void pixel is ignored
  y.at<uint8_t>(0, 1) = 1;
  EXPECT_THROW(CheckScoresAndLabels(s, y, "a"), std::invalid_argument);
}

TEST(PixelLabels, WrongTypesRejected) {
  cv::Mat y(2, 2, CV_8UC1, cv::Scalar(0));
  EXPECT_THROW(CheckScoresAndLabels(cv::Mat(2, 2, CV_64FC1), y, "a"), std::invalid_argument);
  EXPECT_THROW(CheckScoresAndLabels(cv::Mat(2, 2, CV_32FC1), cv::Mat(2, 2, CV_16UC1), "a"),
               std::invalid_argument);
}

}  // namespace
}  // namespace flowclas::eval
