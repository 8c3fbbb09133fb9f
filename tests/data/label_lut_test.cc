#include "data/label_lut.h"

#include <gtest/gtest.h>

namespace flowclas::data {
namespace {

TEST(LabelLut, MapsKnownValuesAndRejectsUnknownOnesNamingFileAndValue) {
  LabelLut lut = LabelLut::Identity({0, 1, 255});
  lut.Map(2, 1);
  cv::Mat y = (cv::Mat_<uint8_t>(1, 4) << 0, 2, 255, 1);
  lut.Apply(&y, "f.png");
  EXPECT_EQ(y.at<uint8_t>(0, 0), 0);
  EXPECT_EQ(y.at<uint8_t>(0, 1), 1);
  EXPECT_EQ(y.at<uint8_t>(0, 2), 255);
  EXPECT_EQ(y.at<uint8_t>(0, 3), 1);
  cv::Mat bad = (cv::Mat_<uint8_t>(1, 3) << 0, 7, 1);
  try {
    lut.Apply(&bad, "ra/labels_semantic.png");
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("ra/labels_semantic.png"), std::string::npos) << m;
    EXPECT_NE(m.find("value 7"), std::string::npos) << m;
    EXPECT_NE(m.find("0, 1, 2, 255"), std::string::npos) << m;
  }
}

TEST(LabelLut, RangeAcceptsClassesAndExtras) {
  const LabelLut lut = LabelLut::Range(19, {255});
  EXPECT_TRUE(lut.Known(18));
  EXPECT_FALSE(lut.Known(19));
  EXPECT_TRUE(lut.Known(255));
  EXPECT_FALSE(lut.Known(254));
  EXPECT_THROW(LabelLut().Map(300, 1), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas::data
