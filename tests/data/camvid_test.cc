#include "data/camvid.h"

#include <gtest/gtest.h>

#include "data/cityscapes.h"
#include "tests/test_data.h"

namespace flowclas::data {
namespace {

TEST(CamVid, ReadsRealSplitsWithElevenClassesAndVoid) {
  REQUIRE_SHARED_DATA(dir, "camvid");
  auto train = OpenCamVid(dir);
  EXPECT_EQ(train->size(), 367);
  EXPECT_EQ(train->num_classes(), 11);
  CamVidOptions o;
  o.split = "test";
  EXPECT_EQ(OpenCamVid(dir, o)->size(), 233);
  const Sample s = train->Get(0);
  EXPECT_EQ(s.image.size(), cv::Size(480, 360));
  double lo, hi;
  cv::Mat no_void = s.labels.clone();
  no_void.setTo(0, s.labels == 255);
  cv::minMaxLoc(no_void, &lo, &hi);
  EXPECT_LE(hi, 10);
  EXPECT_EQ(cv::countNonZero(s.labels == 11), 0) << "void must become 255";
}

TEST(CamVid, MapsToCityscapesTrainIds) {
  REQUIRE_SHARED_DATA(dir, "camvid");
  CamVidOptions o;
  o.to_cityscapes = true;
  auto cs = OpenCamVid(dir, o);
  EXPECT_EQ(cs->num_classes(), 19);
  const Sample raw = OpenCamVid(dir)->Get(3), mapped = cs->Get(3);
  for (int r = 0; r < raw.labels.rows; r += 7)
    for (int c = 0; c < raw.labels.cols; c += 7) {
      const int v = raw.labels.at<uint8_t>(r, c);
      ASSERT_EQ(mapped.labels.at<uint8_t>(r, c), v == 255 ? 255 : CamVidToCityscapes(v));
    }
  EXPECT_EQ(CamVidToCityscapes(3), kRoad);
  EXPECT_EQ(CamVidToCityscapes(0), kSky);
  EXPECT_EQ(CamVidToCityscapes(8), kCar);
}

TEST(CamVid, MissingFoldersAreAClearError) {
  EXPECT_THROW(OpenCamVid("/nonexistent/camvid"), std::runtime_error);
}

}  // namespace
}  // namespace flowclas::data
