#include "data/train_loader.h"

#include <gtest/gtest.h>

#include "data/label_lut.h"
#include "data/synthetic_dataset.h"
#include "encoders/builtin_encoder.h"

namespace flowclas::data {
namespace {

struct Parts {
  std::shared_ptr<Dataset> inliers;
  std::shared_ptr<OutlierBank> outliers;
  std::shared_ptr<encoders::Encoder> encoder = std::make_shared<encoders::BuiltinEncoder>();
};

Parts MakeParts() {
  SyntheticDatasetOptions d;
  d.size = 5;
  d.scene.height = 72;
  d.scene.width = 120;
  SyntheticOutlierOptions o;
  o.size = 7;
  o.height = 60;
  o.width = 80;
  return {std::make_shared<SyntheticDataset>(d), std::make_shared<SyntheticOutlierBank>(o)};
}

TrainLoaderOptions Options(int threads, uint64_t seed) {
  TrainLoaderOptions o;
  o.batch_size = 3;
  o.seed = seed;
  o.num_threads = threads;
  o.mix.height = 60;  // not a multiple of 8: labels and images get padded to 64
  o.mix.width = 100;  // -> 104
  return o;
}

void ExpectSame(const TrainBatch& a, const TrainBatch& b) {
  ASSERT_EQ(a.step, b.step);
  ASSERT_EQ(a.features_mix.shape(), b.features_mix.shape());
  for (int64_t i = 0; i < a.features_mix.numel(); ++i) ASSERT_EQ(a.features_mix[i], b.features_mix[i]);
  for (int64_t i = 0; i < a.features_out.numel(); ++i) ASSERT_EQ(a.features_out[i], b.features_out[i]);
  for (int64_t i = 0; i < a.labels_mix.numel(); ++i) ASSERT_EQ(a.labels_mix[i], b.labels_mix[i]);
  for (int64_t i = 0; i < a.labels_out.numel(); ++i) ASSERT_EQ(a.labels_out[i], b.labels_out[i]);
  EXPECT_EQ(a.names, b.names);
}

TEST(TrainLoader, BatchShapesAndPaddedLabels) {
  Parts p = MakeParts();
  TrainLoader loader(p.inliers, p.outliers, p.encoder, Options(1, 1));
  const TrainBatch b = loader.Next();
  EXPECT_EQ(b.step, 0);
  EXPECT_EQ(b.features_mix.shape(), (Shape{3, encoders::BuiltinEncoder::kChannels, 8, 13}));
  EXPECT_EQ(b.features_out.shape(), b.features_mix.shape());
  EXPECT_EQ(b.labels_mix.shape(), (Shape{3, 64, 104}));
  EXPECT_EQ(b.content, cv::Rect(2, 2, 100, 60));
  EXPECT_EQ(b.labels_mix.at(0, 0, 0, 0), kVoidLabel);  // padding
  int pasted = 0;
  for (int64_t i = 0; i < b.labels_mix.numel(); ++i) pasted += b.labels_mix[i] == kOutlierLabel;
  EXPECT_GT(pasted, 0);
  EXPECT_EQ(loader.Next().step, 1);
  EXPECT_EQ(loader.steps_per_epoch(), 2);
}

TEST(TrainLoader, ReproducibleWhateverTheThreadCount) {
  Parts p = MakeParts();
  TrainLoader sync(p.inliers, p.outliers, p.encoder, Options(0, 9));
  TrainLoader one(p.inliers, p.outliers, p.encoder, Options(1, 9));
  TrainLoader two(p.inliers, p.outliers, p.encoder, Options(2, 9));
  for (int s = 0; s < 4; ++s) {
    const TrainBatch a = sync.Next(), b = one.Next(), c = two.Next();
    ExpectSame(a, b);
    ExpectSame(a, c);
  }
  TrainLoader other(p.inliers, p.outliers, p.encoder, Options(0, 10));
  TrainLoader same(p.inliers, p.outliers, p.encoder, Options(0, 9));
  const TrainBatch x = other.Next(), y = same.Next();
  int diff = 0;
  for (int64_t i = 0; i < x.labels_mix.numel(); ++i) diff += x.labels_mix[i] != y.labels_mix[i];
  EXPECT_GT(diff, 0) << "another seed gave the same batch";
}

TEST(TrainLoader, StartStepResumesTheSameSequence) {
  Parts p = MakeParts();
  TrainLoader full(p.inliers, p.outliers, p.encoder, Options(1, 4));
  TrainLoaderOptions resumed_options = Options(2, 4);
  resumed_options.start_step = 3;
  TrainLoader resumed(p.inliers, p.outliers, p.encoder, resumed_options);
  for (int s = 0; s < 3; ++s) full.Next();
  for (int s = 0; s < 2; ++s) ExpectSame(full.Next(), resumed.Next());
}

TEST(TrainLoader, EpochsVisitEveryInlierOnce) {
  Parts p = MakeParts();
  TrainLoader loader(p.inliers, p.outliers, p.encoder, Options(0, 4));
  for (int epoch = 0; epoch < 2; ++epoch) {
    std::vector<int> seen(5, 0);
    for (int k = 0; k < 5; ++k) ++seen[loader.InlierIndex(epoch * 5 + k)];
    for (int s : seen) EXPECT_EQ(s, 1);
  }
}

// A dataset whose third image is unreadable: the error reaches the consumer.
class Broken : public Dataset {
 public:
  int64_t size() const override { return 4; }
  Sample Get(int64_t i) const override {
    if (i == 2) throw std::runtime_error("broken.png: cannot decode");
    return inner_.Get(i);
  }
  LabelKind kind() const override { return LabelKind::kSemantic; }
  int num_classes() const override { return 19; }
  std::string Describe() const override { return "broken"; }

 private:
  SyntheticDataset inner_{[] {
    SyntheticDatasetOptions o;
    o.size = 4;
    o.scene.height = 72;
    o.scene.width = 120;
    return o;
  }()};
};

TEST(TrainLoader, WorkerErrorsAreRethrownByNext) {
  Parts p = MakeParts();
  TrainLoaderOptions o = Options(2, 0);
  o.shuffle = false;
  o.batch_size = 1;
  TrainLoader loader(std::make_shared<Broken>(), p.outliers, p.encoder, o);
  loader.Next();
  loader.Next();
  EXPECT_THROW(loader.Next(), std::runtime_error);
  EXPECT_EQ(loader.Next().step, 3);
}

}  // namespace
}  // namespace flowclas::data
