#include "data/folder_dataset.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "tests/temp_path.h"

namespace flowclas::data {
namespace {

namespace fs = std::filesystem;

std::string MakeFolder(const std::string& name, const std::string& json, int label_value) {
  const fs::path d = fs::path(::flowclas::testing::UniqueTempPath("folder_" + name));
  fs::remove_all(d);
  fs::create_directories(d / "images");
  fs::create_directories(d / "labels");
  cv::imwrite((d / "images" / "a.jpg").string(), cv::Mat(6, 8, CV_8UC3, cv::Scalar(1, 2, 3)));
  cv::Mat y(6, 8, CV_8UC1, cv::Scalar(0));
  y.at<uint8_t>(1, 1) = static_cast<uint8_t>(label_value);
  cv::imwrite((d / "labels" / "a.png").string(), y);
  std::ofstream(d / "dataset.json") << json;
  return d.string();
}

TEST(FolderDataset, SemanticWithValueMapping) {
  const std::string dir =
      MakeFolder("sem", R"({"kind": "semantic", "num_classes": 3, "values": {"0": 2, "9": 255}})", 9);
  auto ds = OpenFolderDataset(dir);
  EXPECT_EQ(ds->kind(), LabelKind::kSemantic);
  EXPECT_EQ(ds->num_classes(), 3);
  const Sample s = ds->Get(0);
  EXPECT_EQ(s.name, "a");
  EXPECT_EQ(s.labels.at<uint8_t>(0, 0), 2);
  EXPECT_EQ(s.labels.at<uint8_t>(1, 1), 255);
}

TEST(FolderDataset, AnomalyDefaultsAndUnknownValues) {
  auto ok = OpenFolderDataset(MakeFolder("anom", R"({"kind": "anomaly"})", 1));
  EXPECT_EQ(ok->kind(), LabelKind::kAnomaly);
  EXPECT_EQ(ok->Get(0).labels.at<uint8_t>(1, 1), 1);
  auto bad = OpenFolderDataset(MakeFolder("anom_bad", R"({"kind": "anomaly"})", 3));
  try {
    bad->Get(0);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("a.png"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("value 3"), std::string::npos) << e.what();
  }
}

TEST(FolderDataset, BadDescriptionsAreRejected) {
  EXPECT_THROW(OpenFolderDataset(MakeFolder("j1", "{not json", 0)), std::runtime_error);
  EXPECT_THROW(OpenFolderDataset(MakeFolder("j2", R"({"kind": "other"})", 0)), std::runtime_error);
  EXPECT_THROW(OpenFolderDataset(MakeFolder("j3", R"({"kind": "semantic"})", 0)),
               std::runtime_error);
  // A project value outside the kind's range.
  EXPECT_THROW(OpenFolderDataset(MakeFolder("j4", R"({"kind": "anomaly", "values": {"0": 4}})", 0)),
               std::runtime_error);
  EXPECT_THROW(OpenFolderDataset("/nonexistent/folder"), std::runtime_error);
}

TEST(FolderDataset, MissingLabelNamesTheExpectedFile) {
  const std::string dir = MakeFolder("missing", R"({"kind": "anomaly"})", 0);
  cv::imwrite(dir + "/images/b.png", cv::Mat(6, 8, CV_8UC3, cv::Scalar(0)));
  try {
    OpenFolderDataset(dir);
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("labels/b.png"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace flowclas::data
