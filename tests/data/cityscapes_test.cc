#include "data/cityscapes.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <set>

#include "tests/temp_path.h"
#include "tests/test_data.h"

namespace flowclas::data {
namespace {

TEST(Cityscapes, ReadsRealFramesWithTrainIds) {
  REQUIRE_SHARED_DATA(dir, "cityscapes");
  auto ds = OpenCityscapes(dir);
  EXPECT_EQ(ds->size(), 8);
  EXPECT_EQ(ds->kind(), LabelKind::kSemantic);
  EXPECT_EQ(ds->num_classes(), 19);
  const Sample s = ds->Get(0);
  EXPECT_EQ(s.name, "aachen_000000_000019");
  EXPECT_EQ(s.image.size(), cv::Size(2048, 1024));
  EXPECT_EQ(s.labels.size(), s.image.size());
  std::set<int> values;
  for (int r = 0; r < s.labels.rows; r += 4)
    for (int c = 0; c < s.labels.cols; c += 4) values.insert(s.labels.at<uint8_t>(r, c));
  for (int v : values) EXPECT_TRUE(v < 19 || v == 255) << v;
  EXPECT_TRUE(values.count(0)) << "a road frame without road";
}

TEST(Cityscapes, LabelIdsConvertToTheSameTrainIds) {
  REQUIRE_SHARED_DATA(dir, "cityscapes");
  CityscapesOptions o;
  o.labels = CityscapesOptions::Labels::kLabelIds;
  const Sample a = OpenCityscapes(dir)->Get(1);
  const Sample b = OpenCityscapes(dir, o)->Get(1);
  // The shared copy's two label files were rasterised separately and disagree on about 0.6% of
  // pixels along object boundaries; the id table itself must account for everything else.
  EXPECT_LT(cv::countNonZero(a.labels != b.labels), 0.02 * a.labels.total());
  EXPECT_GT(cv::countNonZero(b.labels == kRoad), 0.2 * a.labels.total());
}

TEST(Cityscapes, WrongLayoutIsAClearError) {
  const auto tmp = std::filesystem::path(::flowclas::testing::UniqueTempPath("cityscapes_empty"));
  std::filesystem::create_directories(tmp);
  try {
    OpenCityscapes(tmp.string());
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("leftImg8bit"), std::string::npos) << e.what();
  }
  REQUIRE_SHARED_DATA(dir, "cityscapes");
  CityscapesOptions val;
  val.split = "val";
  EXPECT_THROW(OpenCityscapes(dir, val), std::runtime_error);
}

TEST(Cityscapes, LabelIdTable) {
  const LabelLut lut = CityscapesLabelIdsToTrainIds();
  EXPECT_EQ(lut(7), kRoad);
  EXPECT_EQ(lut(26), kCar);
  EXPECT_EQ(lut(33), kBicycle);
  EXPECT_EQ(lut(0), 255);
  EXPECT_EQ(lut(6), 255);
  EXPECT_FALSE(lut.Known(34));
  EXPECT_STREQ(CityscapesClassName(10), "sky");
}

}  // namespace
}  // namespace flowclas::data
