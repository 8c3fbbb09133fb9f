#include "data/synthetic_dataset.h"

#include <stdexcept>

#include "data/cityscapes.h"
#include "data/rng.h"

namespace flowclas::data {

namespace {
const char* SplitName(SyntheticSplit s) {
  return s == SyntheticSplit::kTrain ? "train" : (s == SyntheticSplit::kVal ? "val" : "test");
}
}  // namespace

SyntheticDataset::SyntheticDataset(const SyntheticDatasetOptions& options) : options_(options) {
  size_ = options.size >= 0 ? options.size : (options.split == SyntheticSplit::kTrain ? 200 : 50);
  if (size_ <= 0) throw std::invalid_argument("synthetic dataset: size must be positive");
  if (options.scene.height < 32 || options.scene.width < 32)
    throw std::invalid_argument("synthetic dataset: scenes must be at least 32 x 32");
}

Sample SyntheticDataset::Get(int64_t index) const {
  if (index < 0 || index >= size_)
    throw std::out_of_range("synthetic dataset: index " + std::to_string(index));
  const uint64_t seed = SampleSeed(options_.seed, index, static_cast<uint64_t>(options_.split) + 1);
  Sample s = options_.split == SyntheticSplit::kTest ? GenerateAnomalyScene(seed, options_.scene)
                                                     : GenerateRoadScene(seed, options_.scene);
  s.name = std::string("synthetic_") + SplitName(options_.split) + "_" + std::to_string(index);
  return s;
}

LabelKind SyntheticDataset::kind() const {
  return options_.split == SyntheticSplit::kTest ? LabelKind::kAnomaly : LabelKind::kSemantic;
}

int SyntheticDataset::num_classes() const {
  return options_.split == SyntheticSplit::kTest ? 2 : kCityscapesNumClasses;
}

std::string SyntheticDataset::Describe() const {
  return std::string("synthetic ") + SplitName(options_.split) + ": " + std::to_string(size_) +
         " scenes " + std::to_string(options_.scene.width) + "x" +
         std::to_string(options_.scene.height) + ", seed " + std::to_string(options_.seed);
}

SyntheticOutlierBank::SyntheticOutlierBank(const SyntheticOutlierOptions& options)
    : options_(options) {
  if (options.size <= 0) throw std::invalid_argument("synthetic outliers: size must be positive");
}

OutlierSample SyntheticOutlierBank::Get(int64_t index) const {
  if (index < 0 || index >= options_.size)
    throw std::out_of_range("synthetic outliers: index " + std::to_string(index));
  OutlierSample o = GenerateOutlierObject(SampleSeed(options_.seed, index, 101), options_.height,
                                          options_.width);
  o.name = "synthetic_outlier_" + std::to_string(index);
  return o;
}

std::string SyntheticOutlierBank::Describe() const {
  return "synthetic outliers: " + std::to_string(options_.size) + " objects, seed " +
         std::to_string(options_.seed);
}

}  // namespace flowclas::data
