#ifndef FLOWCLAS_DATA_SYNTHETIC_DATASET_H_
#define FLOWCLAS_DATA_SYNTHETIC_DATASET_H_

// The synthetic road scenes (synthetic_scene.h) as a Dataset and an OutlierBank — the built-in
// default that needs no files. Specs (dataset_spec.h): "synthetic:train", "synthetic:test",
// "synthetic,size=50,seed=7,height=128,width=256:test", outlier bank "synthetic".
//
//   SyntheticDataset train({.split = SyntheticSplit::kTrain});   // semantic, Cityscapes ids
//   SyntheticDataset test({.split = SyntheticSplit::kTest});     // anomaly: 0 / 1 / 255
//   SyntheticOutlierBank outliers({});                            // 254 object / 0 background
//
// Sample i of a split is a pure function of (seed, split, i): the splits draw from different
// streams, so train, val and test never share a scene, and the test anomalies come from a shape
// and texture family the training outliers never use.

#include <cstdint>
#include <string>

#include "data/dataset.h"
#include "data/outlier_bank.h"
#include "data/synthetic_scene.h"

namespace flowclas::data {

enum class SyntheticSplit { kTrain, kVal, kTest };

struct SyntheticDatasetOptions {
  SyntheticSplit split = SyntheticSplit::kTrain;
  int64_t size = -1;  // -1: 200 train, 50 val, 50 test
  uint64_t seed = 0;
  SyntheticSceneOptions scene;
};

class SyntheticDataset : public Dataset {
 public:
  explicit SyntheticDataset(const SyntheticDatasetOptions& options);
  int64_t size() const override { return size_; }
  Sample Get(int64_t index) const override;
  LabelKind kind() const override;
  int num_classes() const override;
  std::string Describe() const override;

 private:
  SyntheticDatasetOptions options_;
  int64_t size_;
};

struct SyntheticOutlierOptions {
  int64_t size = 500;
  uint64_t seed = 0;
  int height = 240;
  int width = 320;
};

class SyntheticOutlierBank : public OutlierBank {
 public:
  explicit SyntheticOutlierBank(const SyntheticOutlierOptions& options);
  int64_t size() const override { return options_.size; }
  OutlierSample Get(int64_t index) const override;
  std::string Describe() const override;

 private:
  SyntheticOutlierOptions options_;
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_SYNTHETIC_DATASET_H_
