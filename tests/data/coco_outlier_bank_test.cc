#include "data/coco_outlier_bank.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <opencv2/imgcodecs.hpp>

#include "data/label_lut.h"
#include "tests/temp_path.h"
#include "tests/test_data.h"

namespace flowclas::data {
namespace {

namespace fs = std::filesystem;

// A tiny COCO-format set: image 1 (a dog polygon + a crowd RLE + a tiny instance), image 2
// (a car: excluded), image 3 (only a tiny instance: dropped).
std::string MakeCoco(const std::string& name, const std::string& annotations) {
  const fs::path d = fs::path(::flowclas::testing::UniqueTempPath("coco_" + name));
  fs::remove_all(d);
  fs::create_directories(d / "img");
  for (const char* f : {"1.jpg", "2.jpg", "3.jpg"})
    cv::imwrite((d / "img" / f).string(), cv::Mat(40, 60, CV_8UC3, cv::Scalar(50, 100, 150)));
  std::ofstream(d / "ann.json") << R"({
    "images": [{"id": 1, "file_name": "1.jpg", "height": 40, "width": 60},
               {"id": 2, "file_name": "2.jpg", "height": 40, "width": 60},
               {"id": 3, "file_name": "3.jpg", "height": 40, "width": 60}],
    "categories": [{"id": 1, "name": "person"}, {"id": 2, "name": "bicycle"},
                   {"id": 3, "name": "car"}, {"id": 4, "name": "motorcycle"},
                   {"id": 6, "name": "bus"}, {"id": 8, "name": "truck"},
                   {"id": 10, "name": "traffic light"}, {"id": 13, "name": "stop sign"},
                   {"id": 18, "name": "dog"}],
    "annotations": )" << annotations << "}";
  return d.string();
}

const char* kAnnotations = R"([
  {"id": 1, "image_id": 1, "category_id": 18, "iscrowd": 0, "area": 400,
   "segmentation": [[10, 10, 30, 10, 30, 30, 10, 30]]},
  {"id": 2, "image_id": 1, "category_id": 18, "iscrowd": 1, "area": 40,
   "segmentation": {"size": [40, 60], "counts": [1600, 40, 760]}},
  {"id": 3, "image_id": 1, "category_id": 18, "iscrowd": 0, "area": 4,
   "segmentation": [[50, 2, 52, 2, 52, 4, 50, 4]]},
  {"id": 4, "image_id": 2, "category_id": 3, "iscrowd": 0, "area": 400,
   "segmentation": [[10, 10, 30, 10, 30, 30, 10, 30]]},
  {"id": 5, "image_id": 2, "category_id": 18, "iscrowd": 0, "area": 400,
   "segmentation": [[30, 10, 50, 10, 50, 30, 30, 30]]},
  {"id": 6, "image_id": 3, "category_id": 18, "iscrowd": 0, "area": 4,
   "segmentation": [[50, 2, 52, 2, 52, 4, 50, 4]]}
])";

CocoOutlierOptions Options(const std::string& dir) {
  CocoOutlierOptions o;
  o.annotation_file = dir + "/ann.json";
  o.image_dir = dir + "/img";
  o.min_instance_area = 100;
  return o;
}

TEST(CocoOutlierBank, KeepsObjectsIgnoresCrowdAndTinyDropsRoadClasses) {
  const std::string dir = MakeCoco("basic", kAnnotations);
  CocoOutlierBank bank(Options(dir));
  ASSERT_EQ(bank.size(), 1);  // image 2 shows a car, image 3 only a tiny instance
  const OutlierSample s = bank.Get(0);
  EXPECT_EQ(s.name, "1.jpg");
  EXPECT_EQ(cv::countNonZero(s.mask == kOutlierLabel), 400);
  // Crowd RLE: 40 pixels of column 40 -> 255; tiny instance 2 x 2 -> 255.
  EXPECT_EQ(cv::countNonZero(s.mask == kVoidLabel), 44);
  EXPECT_EQ(s.mask.at<uint8_t>(0, 40), kVoidLabel);
  EXPECT_EQ(s.mask.at<uint8_t>(15, 15), kOutlierLabel);
  EXPECT_EQ(s.mask.at<uint8_t>(35, 5), 0);

  CocoOutlierOptions per_instance = Options(dir);
  per_instance.exclusion = CocoOutlierOptions::Exclusion::kInstance;
  CocoOutlierBank bank2(per_instance);
  ASSERT_EQ(bank2.size(), 2);
  const OutlierSample s2 = bank2.Get(1);
  EXPECT_EQ(s2.mask.at<uint8_t>(15, 15), kVoidLabel);     // the car
  EXPECT_EQ(s2.mask.at<uint8_t>(15, 35), kOutlierLabel);  // the dog
}

TEST(CocoOutlierBank, MalformedInputsAreClearErrors) {
  // A bad annotation is an error only in strict mode; a broken file always is.
  auto expect_error = [](const std::string& name, const std::string& ann, const std::string& what) {
    const std::string dir = MakeCoco(name, ann);
    try {
      CocoOutlierOptions o = Options(dir);
      o.strict_annotations = true;
      CocoOutlierBank bank(o);
      FAIL() << name;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("ann.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_error("trunc", "[{\"id\": 1,", "malformed JSON");
  expect_error("outside",
               R"([{"id": 9, "image_id": 1, "category_id": 18, "area": 400,
                    "segmentation": [[10, 10, 90, 10, 30, 30]]}])",
               "outside");
  expect_error("rle_size",
               R"([{"id": 9, "image_id": 1, "category_id": 18, "area": 4, "iscrowd": 1,
                    "segmentation": {"size": [41, 60], "counts": [0, 2460]}}])",
               "RLE size");
  expect_error("rle_sum",
               R"([{"id": 9, "image_id": 1, "category_id": 18, "area": 4, "iscrowd": 1,
                    "segmentation": {"size": [40, 60], "counts": [0, 10]}}])",
               "RLE");
  expect_error("unknown_image",
               R"([{"id": 9, "image_id": 77, "category_id": 18, "area": 400,
                    "segmentation": [[10, 10, 30, 10, 30, 30]]}])",
               "unknown image");
  expect_error("four_coords",
               R"([{"id": 9, "image_id": 1, "category_id": 18, "area": 0,
                    "segmentation": [[10, 10, 30, 10]]}])",
               "annotation 9: polygon with 4 coordinates");

  auto expect_file_error = [](const std::string& name, const std::string& text,
                              const std::string& what) {
    const std::string dir = MakeCoco(name, "[]");
    std::ofstream(dir + "/ann.json") << text;
    try {
      CocoOutlierBank bank(Options(dir));
      FAIL() << name;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("ann.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expect_file_error("toplevel", "[1, 2]", "not a COCO instances file");
  expect_file_error("no_images", R"({"annotations": [], "categories": []})",
                    "needs images, annotations and categories");
  expect_file_error("images_object", R"({"images": {"a": {}}, "annotations": [],
                                         "categories": []})",
                    "must be arrays");
  expect_file_error("image_fields", R"({"images": [{"id": 1, "file_name": "1.jpg"}],
                                        "annotations": [], "categories": []})",
                    "has no \"height\"");
  expect_file_error("image_huge", R"({"images": [{"id": 1, "file_name": "1.jpg",
                                      "height": 100000, "width": 100000}],
                                      "annotations": [], "categories": []})",
                    "more than the limit");
}

// The degenerate annotations of the real train2017 file: each is skipped and counted, the rest of
// the file is used, points up to 1 px outside are clipped.
TEST(CocoOutlierBank, BadAnnotationsAreSkippedAndCounted) {
  const std::string dir = MakeCoco("lenient", R"([
    {"id": 1, "image_id": 1, "category_id": 18, "iscrowd": 0, "area": 400,
     "segmentation": [[10, 10, 30, 10, 30, 30, 10, 30]]},
    {"id": 11, "image_id": 1, "category_id": 18, "iscrowd": 0, "area": 0,
     "segmentation": [[10, 10, 30, 10]]},
    {"id": 12, "image_id": 1, "category_id": 18, "area": 400,
     "segmentation": [[10, 10, 90, 10, 30, 30]]},
    {"id": 13, "image_id": 77, "category_id": 18, "area": 400,
     "segmentation": [[10, 10, 30, 10, 30, 30]]},
    {"id": 14, "image_id": 1, "category_id": 18, "iscrowd": 1, "area": 4,
     "segmentation": {"size": [40, 60], "counts": [0, 10]}},
    {"id": 15, "image_id": 3, "category_id": 18, "iscrowd": 0, "area": 2400,
     "segmentation": [[-0.9, -1.0, 60.7, -0.2, 60.99, 41, -1, 40.5]]},
    {"id": 16, "image_id": 2, "category_id": 3, "iscrowd": 0, "area": 9,
     "segmentation": [[1, 1, 2, 2]]},
    {"id": 17, "image_id": 2, "category_id": 18, "iscrowd": 0, "area": 400,
     "segmentation": [[30, 10, 50, 10, 50, 30, 30, 30]]}
  ])");
  CocoOutlierBank bank(Options(dir));
  EXPECT_EQ(bank.skipped_annotations(), 5);
  const std::string& line = bank.skipped_summary();
  EXPECT_NE(line.find("ann.json: skipped 5 bad annotations (ids 11, 12, 13, 14, 16"),
            std::string::npos)
      << line;
  EXPECT_NE(line.find("first: annotation 11: polygon with 4 coordinates"), std::string::npos)
      << line;
  EXPECT_NE(bank.Describe().find("5 bad annotations skipped"), std::string::npos);
  // Image 2 still counts as showing a car (its car annotation is bad but names the class).
  ASSERT_EQ(bank.size(), 2);
  EXPECT_EQ(bank.Get(0).name, "1.jpg");
  EXPECT_EQ(cv::countNonZero(bank.Get(0).mask == kOutlierLabel), 400);
  // Image 3's polygon, up to 1 px outside on every side, is clipped to the whole image.
  const OutlierSample s3 = bank.Get(1);
  EXPECT_EQ(s3.name, "3.jpg");
  EXPECT_EQ(cv::countNonZero(s3.mask == kOutlierLabel), 40 * 60);
}

TEST(CocoOutlierBank, HugeAreaIsJustLarge) {
  // An area beyond float's range was cast to float (undefined); it is clamped instead.
  const std::string dir = MakeCoco("huge_area", R"([
    {"id": 1, "image_id": 1, "category_id": 18, "iscrowd": 0, "area": 1e300,
     "segmentation": [[10, 10, 30, 10, 30, 30, 10, 30]]}])");
  CocoOutlierBank bank(Options(dir));
  ASSERT_EQ(bank.size(), 1);
  EXPECT_TRUE(bank.images()[0].instances[0].keep);
}

TEST(CocoOutlierBank, CategoriesAndImagesMayComeInAnyOrder) {
  const std::string dir = MakeCoco("order", "[]");
  std::ofstream(dir + "/ann.json") << R"({"annotations": [
      {"id": 1, "image_id": 1, "category_id": 18, "iscrowd": 0, "area": 400,
       "segmentation": [[10, 10, 30, 10, 30, 30, 10, 30]]},
      {"id": 2, "image_id": 2, "category_id": 1, "iscrowd": 0, "area": 400,
       "segmentation": [[10, 10, 30, 10, 30, 30, 10, 30]]},
      {"id": 3, "image_id": 2, "category_id": 18, "iscrowd": 0, "area": 400,
       "segmentation": [[30, 10, 50, 10, 50, 30, 30, 30]]}],
    "info": {"description": "x", "nested": [1, {"a": 2}]},
    "categories": [{"id": 1, "name": "person"}, {"id": 2, "name": "bicycle"},
                   {"id": 3, "name": "car"}, {"id": 4, "name": "motorcycle"},
                   {"id": 6, "name": "bus"}, {"id": 8, "name": "truck"},
                   {"id": 10, "name": "traffic light"}, {"id": 13, "name": "stop sign"},
                   {"id": 18, "name": "dog"}],
    "images": [{"id": 2, "file_name": "2.jpg", "height": 40, "width": 60},
               {"id": 1, "file_name": "1.jpg", "height": 40, "width": 60}]})";
  CocoOutlierBank bank(Options(dir));
  ASSERT_EQ(bank.size(), 1);  // image 2 shows a person
  EXPECT_EQ(bank.Get(0).name, "1.jpg");
  EXPECT_EQ(bank.skipped_annotations(), 0);
  EXPECT_EQ(bank.skipped_summary(), "");
}

TEST(CocoOutlierBank, ReadsRealCocoTiny) {
  REQUIRE_SHARED_DATA(dir, "coco_tiny");
  CocoOutlierOptions o;
  o.annotation_file = dir + "/annotations/instances_val2017.json";
  o.image_dir = dir + "/val2017";
  CocoOutlierBank bank(o);
  EXPECT_GT(bank.size(), 10);
  EXPECT_LT(bank.size(), 80);  // images with people, cars, ... are gone
  for (int64_t i = 0; i < bank.size(); i += 9) {
    const OutlierSample s = bank.Get(i);
    ASSERT_EQ(s.mask.size(), s.image.size());
    EXPECT_GE(cv::countNonZero(s.mask == kOutlierLabel), 1024) << s.name;
    const int n = s.mask.rows * s.mask.cols;
    EXPECT_EQ(cv::countNonZero(s.mask == 0) + cv::countNonZero(s.mask == kOutlierLabel) +
                  cv::countNonZero(s.mask == kVoidLabel),
              n);
  }
}

}  // namespace
}  // namespace flowclas::data
