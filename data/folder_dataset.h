#ifndef FLOWCLAS_DATA_FOLDER_DATASET_H_
#define FLOWCLAS_DATA_FOLDER_DATASET_H_

// A generic folder of images and labels, described by a small JSON file:
//
//   DIR/images/<name>.{png,jpg,jpeg,webp}
//   DIR/labels/<name>.png
//   DIR/dataset.json
//
// dataset.json says what the stored label values mean:
//
//   {"kind": "semantic", "num_classes": 3, "class_names": ["road", "car", "sky"],
//    "values": {"0": 0, "1": 1, "2": 2, "9": 255}}        // stored value -> project value
//   {"kind": "anomaly", "values": {"0": 0, "2": 1, "255": 255}}
//
// "values" is optional: without it a semantic set accepts 0..num_classes-1 and 255 as they are,
// an anomaly set 0, 1 and 255. Project values must be legal for the kind (class ids below
// num_classes or 255; 0, 1 or 255 for anomaly sets); a stored value not listed is an error at
// read time naming the file and the value.
//
//   auto ds = OpenFolderDataset("/data/my_set");

#include <memory>
#include <string>

#include "data/dataset.h"

namespace flowclas::data {

// The image files of `images_dir` (png/jpg/jpeg/webp, sorted) paired with
// `labels_dir`/<stem><suffix> for the first suffix in `label_suffixes` that exists; a missing
// label is an error naming `what` and the expected path.
std::vector<FileEntry> PairByStem(const std::string& images_dir, const std::string& labels_dir,
                                  const std::vector<std::string>& label_suffixes,
                                  const std::string& what);

std::unique_ptr<Dataset> OpenFolderDataset(const std::string& dir);

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_FOLDER_DATASET_H_
