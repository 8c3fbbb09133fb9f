#ifndef FLOWCLAS_DATA_DATASET_H_
#define FLOWCLAS_DATA_DATASET_H_

// Dataset: the one interface behind every reader — a fixed-size, indexable list of
// (image, labels, name) samples.
//
//   std::unique_ptr<Dataset> ds = OpenDataset("cityscapes:/data/cityscapes");  // dataset_spec.h
//   for (int64_t i = 0; i < ds->size(); ++i) {
//     Sample s = ds->Get(i);   // s.image CV_8UC3 RGB, s.labels CV_8UC1 of the same size
//   }
//
// Two kinds of label: kSemantic (class ids 0..num_classes()-1, 255 void; training sets) and
// kAnomaly (0 inlier, 1 anomaly, 255 void; benchmarks). Get() is const and safe to call from
// several threads at once (the loader does). Readers list their files when they are opened, so
// a wrong layout fails early; pixels are read lazily in Get().
//
// FileListDataset is the shared implementation of the file-based readers: a list of
// (image path, label path, name) entries plus a LabelLut that turns stored values into the
// project's values and rejects unknown ones.

#include <cstdint>
#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "data/label_lut.h"

namespace flowclas::data {

enum class LabelKind { kSemantic, kAnomaly };

struct Sample {
  cv::Mat image;   // CV_8UC3, RGB
  cv::Mat labels;  // CV_8UC1, same size as image
  std::string name;
};

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual int64_t size() const = 0;
  virtual Sample Get(int64_t index) const = 0;
  virtual LabelKind kind() const = 0;
  // Semantic sets: the number of classes (ids 0..n-1); anomaly sets: 2.
  virtual int num_classes() const = 0;
  virtual std::string Describe() const = 0;  // "cityscapes train: 2975 images in DIR"
};

struct FileEntry {
  std::string image_path;
  std::string label_path;
  std::string name;
};

class FileListDataset : public Dataset {
 public:
  // Throws naming `description` when `entries` is empty.
  FileListDataset(std::vector<FileEntry> entries, LabelLut lut, LabelKind kind, int num_classes,
                  std::string description);
  int64_t size() const override { return static_cast<int64_t>(entries_.size()); }
  Sample Get(int64_t index) const override;  // reads, checks sizes, applies the LUT
  LabelKind kind() const override { return kind_; }
  int num_classes() const override { return num_classes_; }
  std::string Describe() const override;
  const std::vector<FileEntry>& entries() const { return entries_; }

 private:
  std::vector<FileEntry> entries_;
  LabelLut lut_;
  LabelKind kind_;
  int num_classes_;
  std::string description_;
};

// Throws "<what>: <path> is not a directory (<hint>)" when `path` is not a directory.
void RequireDirectory(const std::string& path, const std::string& what, const std::string& hint);

// Regular files directly in `dir` whose names end with `suffix`, sorted by name.
std::vector<std::string> ListFiles(const std::string& dir, const std::string& suffix = "");

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_DATASET_H_
