#include "data/cityscapes.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

namespace flowclas::data {

namespace fs = std::filesystem;

const char* CityscapesClassName(int id) {
  static const char* kNames[kCityscapesNumClasses] = {
      "road",   "sidewalk", "building", "wall",   "fence",      "pole",      "traffic light",
      "traffic sign", "vegetation", "terrain", "sky", "person", "rider", "car", "truck", "bus",
      "train",  "motorcycle", "bicycle"};
  return (id >= 0 && id < kCityscapesNumClasses) ? kNames[id] : "void";
}

LabelLut CityscapesLabelIdsToTrainIds() {
  LabelLut lut;
  for (int id = 0; id <= 33; ++id) lut.Map(id, kVoidLabel);
  lut.Map(255, kVoidLabel);
  const int kTrainIdOf[kCityscapesNumClasses] = {7,  8,  11, 12, 13, 17, 19, 20, 21, 22,
                                                 23, 24, 25, 26, 27, 28, 31, 32, 33};
  for (int t = 0; t < kCityscapesNumClasses; ++t) lut.Map(kTrainIdOf[t], t);
  return lut;
}

std::unique_ptr<Dataset> OpenCityscapes(const std::string& root,
                                        const CityscapesOptions& options) {
  const std::string hint = "expected the Cityscapes layout leftImg8bit/<split>/<city>/ and "
                           "gtFine/<split>/<city>/";
  const fs::path image_root = fs::path(root) / "leftImg8bit" / options.split;
  const fs::path label_root = fs::path(root) / "gtFine" / options.split;
  RequireDirectory(image_root.string(), "cityscapes", hint);
  RequireDirectory(label_root.string(), "cityscapes", hint);

  std::vector<std::string> cities;
  for (const auto& e : fs::directory_iterator(image_root))
    if (e.is_directory()) cities.push_back(e.path().filename().string());
  std::sort(cities.begin(), cities.end());

  const std::string kImageSuffix = "_leftImg8bit.png";
  bool use_train_ids = options.labels != CityscapesOptions::Labels::kLabelIds;
  std::vector<FileEntry> entries;
  for (const std::string& city : cities) {
    for (const std::string& path : ListFiles((image_root / city).string(), kImageSuffix)) {
      const std::string file = fs::path(path).filename().string();
      const std::string name = file.substr(0, file.size() - kImageSuffix.size());
      const fs::path base = label_root / city / name;
      const std::string train_ids = base.string() + "_gtFine_labelTrainIds.png";
      const std::string label_ids = base.string() + "_gtFine_labelIds.png";
      if (entries.empty() && options.labels == CityscapesOptions::Labels::kAuto)
        use_train_ids = fs::exists(train_ids);  // decided once, from the first frame
      const std::string& label = use_train_ids ? train_ids : label_ids;
      if (!fs::exists(label))
        throw std::runtime_error("cityscapes: missing label " + label + " for image " + path);
      entries.push_back({path, label, name});
    }
  }
  const LabelLut lut = use_train_ids ? LabelLut::Range(kCityscapesNumClasses, {kVoidLabel})
                                     : CityscapesLabelIdsToTrainIds();
  return std::make_unique<FileListDataset>(std::move(entries), lut, LabelKind::kSemantic,
                                           kCityscapesNumClasses,
                                           "cityscapes " + options.split + " (" +
                                               (use_train_ids ? "labelTrainIds" : "labelIds") +
                                               ") in " + root);
}

}  // namespace flowclas::data
