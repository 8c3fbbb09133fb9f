#include "data/anomaly_benchmarks.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <tuple>
#include <opencv2/imgcodecs.hpp>

#include "tests/temp_path.h"
#include "tests/test_data.h"

namespace flowclas::data {
namespace {

namespace fs = std::filesystem;

void ExpectAnomalyLabels(const Sample& s) {
  ASSERT_EQ(s.labels.size(), s.image.size()) << s.name;
  const int n = s.labels.rows * s.labels.cols;
  const int other = n - cv::countNonZero(s.labels == 0) - cv::countNonZero(s.labels == 1) -
                    cv::countNonZero(s.labels == 255);
  EXPECT_EQ(other, 0) << s.name;
}

TEST(AnomalyBenchmarks, FishyscapesStatic) {
  REQUIRE_SHARED_DATA(dir, "fishyscapes_static");
  auto ds = OpenFishyscapes(dir, FishyscapesVariant::kStatic);
  EXPECT_EQ(ds->size(), 30);
  EXPECT_EQ(ds->kind(), LabelKind::kAnomaly);
  int with_anomaly = 0;
  for (int64_t i = 0; i < ds->size(); i += 6) {
    const Sample s = ds->Get(i);
    ExpectAnomalyLabels(s);
    with_anomaly += cv::countNonZero(s.labels == 1) > 0;
  }
  EXPECT_GT(with_anomaly, 0);
  // Frame 2 holds no anomaly at all (README).
  bool found = false;
  for (int64_t i = 0; i < ds->size(); ++i)
    if (ds->Get(i).name == "2") {
      EXPECT_EQ(cv::countNonZero(ds->Get(i).labels == 1), 0);
      found = true;
    }
  EXPECT_TRUE(found);
}

TEST(AnomalyBenchmarks, SmiycTracks) {
  REQUIRE_SHARED_DATA(ra, "smiyc_ra21_val");
  REQUIRE_SHARED_DATA(ro, "smiyc_ro21_val");
  auto at = OpenSmiyc(ra, SmiycTrack::kAnomaly);
  auto ot = OpenSmiyc(ro, SmiycTrack::kObstacle);
  EXPECT_EQ(at->size(), 10);
  EXPECT_EQ(ot->size(), 30);
  const Sample a = at->Get(0), o = ot->Get(0);
  ExpectAnomalyLabels(a);
  ExpectAnomalyLabels(o);
  EXPECT_EQ(a.image.size(), cv::Size(1280, 720));
  EXPECT_EQ(o.image.size(), cv::Size(1920, 1080));
  EXPECT_GT(cv::countNonZero(o.labels == 255), 0) << "obstacle track has off-road void";
}

// One 8 x 8 frame: image at root/<image_dir>/x.jpg, label at root/<label_dir>/x<suffix> holding
// 0, a 3 x 3 square of `anomaly`, and a void row.
fs::path MakeFrame(const std::string& name, const std::string& image_dir,
                   const std::string& label_dir, const std::string& suffix, int anomaly) {
  const fs::path root = fs::path(::flowclas::testing::UniqueTempPath("layout_" + name));
  fs::remove_all(root);
  fs::create_directories(root / image_dir);
  fs::create_directories(root / label_dir);
  cv::imwrite((root / image_dir / "x.jpg").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(9, 9, 9)));
  cv::Mat y(8, 8, CV_8UC1, cv::Scalar(0));
  y(cv::Rect(2, 2, 3, 3)).setTo(anomaly);
  y.row(7).setTo(255);
  cv::imwrite((root / label_dir / ("x" + suffix)).string(), y);
  return root;
}

void ExpectFrame(const Dataset& ds) {
  ASSERT_EQ(ds.size(), 1);
  const Sample s = ds.Get(0);
  EXPECT_EQ(s.name, "x");
  EXPECT_EQ(cv::countNonZero(s.labels == 1), 9);
  EXPECT_EQ(cv::countNonZero(s.labels == 255), 8);
  EXPECT_EQ(cv::countNonZero(s.labels == 0), 64 - 17);
}

TEST(AnomalyBenchmarks, RoadAnomalyAsEvaluationRepositoriesShipIt) {
  for (int anomaly : {1, 2}) {
    const fs::path root = MakeFrame("ra" + std::to_string(anomaly), "images", "labels_masks",
                                    ".png", anomaly);
    ExpectFrame(*OpenRoadAnomaly(root.string()));
  }
  ExpectFrame(*OpenRoadAnomaly(MakeFrame("ra_orig", "original", "labels", ".png", 2).string()));
  try {
    OpenRoadAnomaly(::flowclas::testing::UniqueTempPath("layout_none"));
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("labels_masks/<n>.png"), std::string::npos) << e.what();
  }
}

TEST(AnomalyBenchmarks, FishyscapesAndSmiycAcceptEveryCommonLayout) {
  for (const auto& [images, labels, suffix] :
       {std::tuple{"images", "labels_masks", ".png"}, std::tuple{"images", "labels", ".png"},
        std::tuple{"original", "labels", ".png"}, std::tuple{"images", "labels_masks", "_labels.png"}}) {
    const fs::path root = MakeFrame(std::string("fs_") + images + labels + suffix, images, labels,
                                    suffix, 1);
    ExpectFrame(*OpenFishyscapes(root.string(), FishyscapesVariant::kLostAndFound));
  }
  for (const std::string suffix : {".png", "_labels_semantic.png"}) {
    const fs::path root = MakeFrame("smiyc" + suffix, "dataset_ObstacleTrack/images",
                                    "dataset_ObstacleTrack/labels_masks", suffix, 1);
    ExpectFrame(*OpenSmiyc(root.string(), SmiycTrack::kObstacle));
  }
}

TEST(AnomalyBenchmarks, RoadAnomalyMapsTwoToAnomaly) {
  const fs::path root = fs::path(::flowclas::testing::UniqueTempPath("road_anomaly"));
  fs::remove_all(root);
  fs::create_directories(root / "frames" / "x.labels");
  cv::imwrite((root / "frames" / "x.jpg").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(9, 9, 9)));
  cv::Mat y(8, 8, CV_8UC1, cv::Scalar(0));
  y(cv::Rect(2, 2, 3, 3)).setTo(2);
  cv::imwrite((root / "frames" / "x.labels" / "labels_semantic.png").string(), y);
  auto ds = OpenRoadAnomaly(root.string());
  const Sample s = ds->Get(0);
  EXPECT_EQ(cv::countNonZero(s.labels == 1), 9);
  EXPECT_EQ(cv::countNonZero(s.labels == 2), 0);
  y.at<uint8_t>(0, 0) = 5;
  cv::imwrite((root / "frames" / "x.labels" / "labels_semantic.png").string(), y);
  try {
    ds->Get(0);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("labels_semantic.png"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("value 5"), std::string::npos) << e.what();
  }
}

TEST(AnomalyBenchmarks, WrongLayoutAndSizeMismatch) {
  EXPECT_THROW(OpenFishyscapes("/nonexistent", FishyscapesVariant::kLostAndFound),
               std::runtime_error);
  const fs::path root = fs::path(::flowclas::testing::UniqueTempPath("fishy_mismatch"));
  fs::remove_all(root);
  fs::create_directories(root / "images");
  fs::create_directories(root / "labels");  // the Lost&Found name of the label folder
  cv::imwrite((root / "images" / "0.png").string(), cv::Mat(8, 8, CV_8UC3, cv::Scalar(0)));
  cv::imwrite((root / "labels" / "0.png").string(), cv::Mat(8, 9, CV_8UC1, cv::Scalar(0)));
  auto ds = OpenFishyscapes(root.string(), FishyscapesVariant::kLostAndFound);
  try {
    ds->Get(0);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("labels/0.png"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace flowclas::data
