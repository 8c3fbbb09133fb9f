#include "data/concat_dataset.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace flowclas::data {

ConcatDataset::ConcatDataset(std::vector<std::unique_ptr<Dataset>> parts)
    : parts_(std::move(parts)) {
  if (parts_.empty()) throw std::runtime_error("ConcatDataset: no datasets to join");
  offsets_.push_back(0);
  for (const auto& part : parts_) {
    const Dataset& first = *parts_.front();
    if (part->kind() != first.kind() || part->num_classes() != first.num_classes())
      throw std::runtime_error(
          "cannot join datasets whose labels differ: " + first.Describe() + " has " +
          std::to_string(first.num_classes()) + " classes, " + part->Describe() + " has " +
          std::to_string(part->num_classes()) +
          (part->kind() != first.kind() ? " and another label kind" : "") +
          " (camvid takes map=cityscapes to join Cityscapes)");
    offsets_.push_back(offsets_.back() + part->size());
  }
}

Sample ConcatDataset::Get(int64_t index) const {
  if (index < 0 || index >= size())
    throw std::out_of_range(Describe() + ": index " + std::to_string(index) + " of " +
                            std::to_string(size()));
  const size_t k = std::upper_bound(offsets_.begin(), offsets_.end(), index) - offsets_.begin() - 1;
  return parts_[k]->Get(index - offsets_[k]);
}

std::string ConcatDataset::Describe() const {
  std::string d;
  for (const auto& part : parts_) d += (d.empty() ? "" : " + ") + part->Describe();
  return parts_.size() == 1 ? d : d + " (" + std::to_string(size()) + " images)";
}

}  // namespace flowclas::data
