#include "data/coco_mask.h"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

#include "tests/test_data.h"

namespace flowclas::data {
namespace {

TEST(CocoMask, DecodesColumnMajorRuns) {
  // 3 x 2 mask, column-major: col 0 = (0, 1, 1), col 1 = (1, 0, 0).
  const cv::Mat m = DecodeRle({1, 3, 2}, 3, 2);
  EXPECT_EQ(m.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(m.at<uint8_t>(1, 0), 1);
  EXPECT_EQ(m.at<uint8_t>(2, 0), 1);
  EXPECT_EQ(m.at<uint8_t>(0, 1), 1);
  EXPECT_EQ(m.at<uint8_t>(1, 1), 0);
  EXPECT_EQ(m.at<uint8_t>(2, 1), 0);
  EXPECT_THROW(DecodeRle({1, 3}, 3, 2), std::runtime_error);   // covers 4 of 6 pixels
  EXPECT_THROW(DecodeRle({1, -1, 6}, 3, 2), std::runtime_error);
}

TEST(CocoMask, RandomMasksRoundTripThroughRunsAndCompressedStrings) {
  std::mt19937 rng(3);
  for (int trial = 0; trial < 20; ++trial) {
    const int h = 5 + rng() % 40, w = 5 + rng() % 40;
    cv::Mat m(h, w, CV_8UC1);
    // Blocky random masks give long runs (large counts, large differences, negative deltas).
    for (int r = 0; r < h; ++r)
      for (int c = 0; c < w; ++c) m.at<uint8_t>(r, c) = ((r / 3 + c / (1 + trial % 5) + rng() % 2) % 3) == 0;
    const std::vector<int64_t> counts = EncodeRle(m);
    EXPECT_EQ(cv::countNonZero(DecodeRle(counts, h, w) != m), 0);
    const std::string s = EncodeRleString(counts);
    EXPECT_EQ(ParseRleString(s), counts) << s;
  }
  // A value pycocotools produces: counts [0, 5, 3, 600] (negative-free) and a large one.
  EXPECT_EQ(ParseRleString(EncodeRleString({0, 5, 3, 600, 123456})),
            (std::vector<int64_t>{0, 5, 3, 600, 123456}));
  EXPECT_THROW(ParseRleString("\x01"), std::runtime_error);
}

TEST(CocoMask, PolygonAreaMatchesGeometry) {
  // Axis-aligned square covering pixels x 2..5, y 3..6.
  const cv::Mat m = RasterizePolygons({{2, 3, 6, 3, 6, 7, 2, 7}}, 10, 10);
  EXPECT_EQ(cv::countNonZero(m), 16);
  EXPECT_EQ(m.at<uint8_t>(3, 2), 1);
  EXPECT_EQ(m.at<uint8_t>(6, 5), 1);
  EXPECT_EQ(m.at<uint8_t>(7, 5), 0);
  EXPECT_EQ(m.at<uint8_t>(3, 6), 0);
  // Points outside the image are an error naming the annotation.
  try {
    RasterizePolygons({{2, 3, 16, 3, 6, 7}}, 10, 10, "ann 7");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("ann 7"), std::string::npos);
  }
  EXPECT_THROW(RasterizePolygons({{1, 2, 3}}, 10, 10), std::runtime_error);
}

TEST(CocoMask, RealAnnotationsMatchTheirAreas) {
  REQUIRE_SHARED_DATA(dir, "coco_tiny");
  std::ifstream in(dir + "/annotations/instances_val2017.json");
  nlohmann::json j;
  in >> j;
  std::map<int64_t, std::pair<int, int>> size;
  for (const auto& im : j["images"]) size[im["id"]] = {im["height"], im["width"]};
  int rle = 0, poly = 0;
  for (const auto& a : j["annotations"]) {
    const auto [h, w] = size.at(a["image_id"]);
    const double area = a["area"];
    const auto& seg = a["segmentation"];
    if (seg.is_object()) {
      const std::vector<int64_t> counts =
          seg["counts"].is_string() ? ParseRleString(seg["counts"].get<std::string>())
                                    : seg["counts"].get<std::vector<int64_t>>();
      // COCO's "area" of crowd regions is not their RLE area, but the bbox is the RLE's tight
      // box: that checks the column-major orientation.
      const cv::Rect box = cv::boundingRect(DecodeRle(counts, h, w));
      const std::vector<double> bb = a["bbox"];
      EXPECT_NEAR(box.x, bb[0], 1.01);
      EXPECT_NEAR(box.y, bb[1], 1.01);
      EXPECT_NEAR(box.width, bb[2], 1.01);
      EXPECT_NEAR(box.height, bb[3], 1.01);
      ++rle;
    } else if (area > 500 && poly < 200) {
      const cv::Mat m =
          RasterizePolygons(seg.get<std::vector<std::vector<double>>>(), h, w);
      EXPECT_NEAR(cv::countNonZero(m), area, 0.06 * area + 20) << a["id"];
      ++poly;
    }
  }
  EXPECT_GT(rle, 0);
  EXPECT_GT(poly, 50);
}

// Fuzz findings of tests/fuzz/coco_mask_fuzz.cc (regression inputs in tests/fuzz/corpus/coco_mask/).
TEST(CocoMask, OverlongAndHugeRleCountsAreErrors) {
  // 13 five-bit groups: the 13th shifted past bit 63 (UB) before the length check fired.
  EXPECT_THROW(ParseRleString("gggggggggggggggggd"), std::runtime_error);
  // Counts beyond any image (2^40 and more) are refused, as are their sums in DecodeRle.
  EXPECT_THROW(ParseRleString(EncodeRleString({int64_t{1} << 41, 1})), std::runtime_error);
  EXPECT_THROW(DecodeRle({INT64_MAX, INT64_MAX, 2}, 2, 2), std::runtime_error);
  EXPECT_THROW(DecodeRle({5, -1}, 2, 2), std::runtime_error);
  // Large legal counts still round-trip.
  const std::vector<int64_t> big = {0, int64_t{1} << 32, 3, (int64_t{1} << 33) + 5};
  EXPECT_EQ(ParseRleString(EncodeRleString(big)), big);
}

}  // namespace
}  // namespace flowclas::data
