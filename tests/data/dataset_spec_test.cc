#include "data/dataset_spec.h"

#include <gtest/gtest.h>

#include "tests/test_data.h"

namespace flowclas::data {
namespace {

TEST(DatasetSpec, OpensSyntheticSetsAndBank) {
  auto train = OpenDataset("synthetic,size=3,height=64,width=128:train");
  EXPECT_EQ(train->size(), 3);
  EXPECT_EQ(train->kind(), LabelKind::kSemantic);
  EXPECT_EQ(train->Get(0).image.size(), cv::Size(128, 64));
  auto test = OpenDataset("synthetic,size=2,height=64,width=128:test");
  EXPECT_EQ(test->kind(), LabelKind::kAnomaly);
  auto bank = OpenOutlierBank("synthetic,size=5");
  EXPECT_EQ(bank->size(), 5);
}

TEST(DatasetSpec, PlusJoinsSetsInOrder) {
  auto a = OpenDataset("synthetic,size=2,seed=1,height=64,width=128:train");
  auto b = OpenDataset("synthetic,size=3,seed=2,height=32,width=64:train");
  auto both = OpenDataset("synthetic,size=2,seed=1,height=64,width=128:train+"
                          "synthetic,size=3,seed=2,height=32,width=64:train");
  ASSERT_EQ(both->size(), 5);
  EXPECT_EQ(both->num_classes(), a->num_classes());
  for (int64_t i = 0; i < 5; ++i) {
    const Sample expected = i < 2 ? a->Get(i) : b->Get(i - 2);
    const Sample got = both->Get(i);
    EXPECT_EQ(got.name, expected.name);
    ASSERT_EQ(got.image.size(), expected.image.size()) << i;
    EXPECT_EQ(cv::norm(got.image, expected.image, cv::NORM_INF), 0) << i;
    EXPECT_EQ(cv::norm(got.labels, expected.labels, cv::NORM_INF), 0) << i;
  }
  EXPECT_THROW(both->Get(5), std::out_of_range);
  EXPECT_NE(both->Describe().find(" + "), std::string::npos) << both->Describe();
}

TEST(DatasetSpec, PlusRefusesSetsWhoseLabelsDiffer) {
  // A semantic training set and an anomaly benchmark cannot be one set.
  try {
    OpenDataset("synthetic,size=2:train+synthetic,size=2:test");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("labels differ"), std::string::npos) << e.what();
  }
  EXPECT_THROW(OpenDataset("synthetic:train+"), std::runtime_error);
  EXPECT_THROW(OpenDataset("+synthetic:train"), std::runtime_error);
}

TEST(DatasetSpec, ErrorsQuoteTheSpec) {
  for (const std::string spec : {"nosuchkind:/x", "synthetic,colour=red:train", "synthetic:tset",
                                 "cityscapes", "synthetic,size=abc:train"}) {
    try {
      OpenDataset(spec);
      FAIL() << spec;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find(spec), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(OpenOutlierBank("flickr:/x"), std::runtime_error);
  EXPECT_THROW(OpenDataset("cityscapes:/nonexistent"), std::runtime_error);
}

TEST(DatasetSpec, OpensRealSets) {
  REQUIRE_SHARED_DATA(cs, "cityscapes");
  REQUIRE_SHARED_DATA(cam, "camvid");
  REQUIRE_SHARED_DATA(fs, "fishyscapes_static");
  REQUIRE_SHARED_DATA(coco, "coco_tiny");
  EXPECT_EQ(OpenDataset("cityscapes:" + cs)->size(), 8);
  EXPECT_EQ(OpenDataset("camvid,split=val,map=cityscapes:" + cam)->num_classes(), 19);
  EXPECT_EQ(OpenDataset("fishyscapes_static:" + fs)->size(), 30);
  EXPECT_GT(OpenOutlierBank("coco,split=val:" + coco)->size(), 0);
  // The first real-data run's training set: CamVid as trainIds, then the Cityscapes frames.
  auto both = OpenDataset("camvid,map=cityscapes:" + cam + "+cityscapes:" + cs);
  EXPECT_EQ(both->size(), 367 + 8);
  EXPECT_EQ(both->num_classes(), 19);
  EXPECT_EQ(both->Get(367).image.size(), cv::Size(2048, 1024));
  EXPECT_THROW(OpenDataset("camvid:" + cam + "+cityscapes:" + cs), std::runtime_error);
}

}  // namespace
}  // namespace flowclas::data
