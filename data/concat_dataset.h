#ifndef FLOWCLAS_DATA_CONCAT_DATASET_H_
#define FLOWCLAS_DATA_CONCAT_DATASET_H_

// ConcatDataset: several datasets read as one, in order — index i runs through the first part,
// then the second, and so on. Training on CamVid and the Cityscapes frames together:
//
//   auto both = OpenDataset("camvid,map=cityscapes:/data/camvid+cityscapes:/data/cityscapes");
//
// The parts must agree on what their labels mean: the same LabelKind and the same number of
// classes (CamVid's own 11 classes cannot join Cityscapes' 19; map=cityscapes makes them agree).
// Images keep their own sizes; the loader's crop makes them one size. Sample names are the parts'
// names unchanged, so a name may occur twice when two parts share file names.

#include <memory>
#include <vector>

#include "data/dataset.h"

namespace flowclas::data {

class ConcatDataset : public Dataset {
 public:
  // Throws std::runtime_error when `parts` is empty or the parts disagree on kind or classes
  // (the message names both parts).
  explicit ConcatDataset(std::vector<std::unique_ptr<Dataset>> parts);
  int64_t size() const override { return offsets_.back(); }
  Sample Get(int64_t index) const override;
  LabelKind kind() const override { return parts_.front()->kind(); }
  int num_classes() const override { return parts_.front()->num_classes(); }
  std::string Describe() const override;  // "A + B (N images)"

 private:
  std::vector<std::unique_ptr<Dataset>> parts_;
  std::vector<int64_t> offsets_;  // offsets_[k] = images before part k; back() = size()
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_CONCAT_DATASET_H_
