#include "data/synthetic_scene.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>
#include <set>

#include "data/cityscapes.h"
#include "data/label_lut.h"
#include "data/synthetic_dataset.h"
#include "data/synthetic_shapes.h"

namespace flowclas::data {
namespace {

std::set<int> Values(const cv::Mat& m) {
  std::set<int> v;
  for (int r = 0; r < m.rows; ++r)
    for (int c = 0; c < m.cols; ++c) v.insert(m.at<uint8_t>(r, c));
  return v;
}

TEST(SyntheticScene, RoadScenesHaveTheRoadClassesInPlausiblePlaces) {
  SyntheticSceneOptions o;
  o.height = 128;
  o.width = 256;
  for (uint64_t seed = 0; seed < 8; ++seed) {
    const Sample s = GenerateRoadScene(seed, o);
    ASSERT_EQ(s.image.size(), cv::Size(256, 128));
    const std::set<int> v = Values(s.labels);
    for (int c : {kRoad, kSidewalk, kSky}) EXPECT_TRUE(v.count(c)) << seed << " lacks " << c;
    for (int c : v) EXPECT_TRUE(c < 19 || c == kVoidLabel) << c;
    EXPECT_EQ(s.labels.at<uint8_t>(0, 128), kSky);                          // top centre
    EXPECT_EQ(s.labels.at<uint8_t>(127, 128), kVoidLabel);                  // ego hood
    EXPECT_EQ(s.labels.at<uint8_t>(110, 128) == kRoad || s.labels.at<uint8_t>(110, 128) == kCar ||
                  s.labels.at<uint8_t>(110, 128) == kTruck || s.labels.at<uint8_t>(110, 128) == kVoidLabel,
              true);
  }
}

TEST(SyntheticScene, PureFunctionOfTheSeedAndVaried) {
  const Sample a = GenerateRoadScene(7), b = GenerateRoadScene(7), c = GenerateRoadScene(8);
  EXPECT_EQ(cv::countNonZero(cv::Mat(a.image != b.image).reshape(1)), 0);
  EXPECT_EQ(cv::countNonZero(a.labels != b.labels), 0);
  EXPECT_GT(cv::countNonZero(a.labels != c.labels), 1000);
  // Light varies: mean brightness spreads over scenes.
  double lo = 1e9, hi = 0;
  for (uint64_t s = 0; s < 10; ++s) {
    const double m = cv::mean(GenerateRoadScene(s).image)[0];
    lo = std::min(lo, m);
    hi = std::max(hi, m);
  }
  EXPECT_GT(hi - lo, 15);
}

TEST(SyntheticScene, AnomalyScenesUseZeroOneVoid) {
  for (uint64_t seed = 0; seed < 6; ++seed) {
    const Sample s = GenerateAnomalyScene(seed);
    const std::set<int> v = Values(s.labels);
    EXPECT_TRUE(v.count(0));
    EXPECT_TRUE(v.count(1)) << "every test scene holds an anomaly";
    for (int c : v) EXPECT_TRUE(c == 0 || c == 1 || c == kVoidLabel) << c;
  }
}

TEST(SyntheticScene, OutlierObjectsAreMaskedObjects) {
  const OutlierSample o = GenerateOutlierObject(3);
  EXPECT_EQ(o.image.size(), cv::Size(320, 240));
  const int obj = cv::countNonZero(o.mask == kOutlierLabel);
  EXPECT_GT(obj, 1000);
  EXPECT_EQ(obj + cv::countNonZero(o.mask == 0), 320 * 240);
}

// The test anomalies are concave where the training outliers are convex, so their solidity
// (area / convex hull area) tells the two families apart.
double Solidity(const cv::Mat& mask) {
  std::vector<cv::Point> pts;
  cv::findNonZero(mask, pts);
  std::vector<cv::Point> hull;
  cv::convexHull(pts, hull);
  return cv::countNonZero(mask) / std::max(1.0, cv::contourArea(hull));
}

TEST(SyntheticShapes, TrainAndTestFamiliesDiffer) {
  double train_min = 1, test_max = 0;
  int test_concave = 0;
  for (uint64_t s = 0; s < 40; ++s) {
    std::mt19937_64 rng(s);
    const double tr = Solidity(DrawShape(ShapeFamily::kTrainOutlier, {200, 200}, {100, 100}, 60, rng));
    const double te = Solidity(DrawShape(ShapeFamily::kTestAnomaly, {200, 200}, {100, 100}, 60, rng));
    train_min = std::min(train_min, tr);
    test_max = std::max(test_max, te);
    test_concave += te < 0.9;
  }
  EXPECT_GT(train_min, 0.93);
  EXPECT_GT(test_concave, 20);
}

TEST(SyntheticDataset, SplitsAreDisjointStreams) {
  SyntheticDatasetOptions o;
  o.size = 3;
  o.scene.height = 64;
  o.scene.width = 128;
  SyntheticDataset train(o);
  o.split = SyntheticSplit::kVal;
  SyntheticDataset val(o);
  o.split = SyntheticSplit::kTest;
  SyntheticDataset test(o);
  EXPECT_EQ(train.kind(), LabelKind::kSemantic);
  EXPECT_EQ(test.kind(), LabelKind::kAnomaly);
  EXPECT_GT(cv::countNonZero(cv::Mat(train.Get(0).image != val.Get(0).image).reshape(1)), 100);
  EXPECT_EQ(cv::countNonZero(cv::Mat(train.Get(1).image != train.Get(1).image).reshape(1)), 0);
  EXPECT_THROW(train.Get(3), std::out_of_range);
  SyntheticOutlierBank bank({});
  EXPECT_EQ(bank.size(), 500);
  EXPECT_EQ(bank.Get(4).mask.size(), cv::Size(320, 240));
}

}  // namespace
}  // namespace flowclas::data
