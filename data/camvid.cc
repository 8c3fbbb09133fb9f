#include "data/camvid.h"

#include <filesystem>
#include <stdexcept>

#include "data/cityscapes.h"

namespace flowclas::data {

namespace fs = std::filesystem;

int CamVidToCityscapes(int c) {
  static const int kMap[kCamVidNumClasses] = {kSky,        kBuilding, kPole,  kRoad,
                                              kSidewalk,   kVegetation, kTrafficSign, kFence,
                                              kCar,        kPerson,   kRider};
  if (c < 0 || c >= kCamVidNumClasses) return kVoidLabel;
  return kMap[c];
}

std::unique_ptr<Dataset> OpenCamVid(const std::string& root, const CamVidOptions& options) {
  const std::string hint = "expected CamVid's <split>/ images and <split>annot/ labels";
  const fs::path image_dir = fs::path(root) / options.split;
  const fs::path label_dir = fs::path(root) / (options.split + "annot");
  RequireDirectory(image_dir.string(), "camvid", hint);
  RequireDirectory(label_dir.string(), "camvid", hint);
  std::vector<FileEntry> entries;
  for (const std::string& path : ListFiles(image_dir.string())) {
    const std::string ext = fs::path(path).extension().string();
    if (ext != ".png" && ext != ".jpg" && ext != ".jpeg") continue;
    const std::string stem = fs::path(path).stem().string();
    const std::string label = (label_dir / (stem + ".png")).string();
    if (!fs::exists(label))
      throw std::runtime_error("camvid: missing label " + label + " for image " + path);
    entries.push_back({path, label, stem});
  }
  LabelLut lut;
  for (int c = 0; c < kCamVidNumClasses; ++c)
    lut.Map(c, options.to_cityscapes ? CamVidToCityscapes(c) : c);
  lut.Map(kCamVidVoid, kVoidLabel).Map(kVoidLabel, kVoidLabel);
  const int n = options.to_cityscapes ? kCityscapesNumClasses : kCamVidNumClasses;
  return std::make_unique<FileListDataset>(
      std::move(entries), lut, LabelKind::kSemantic, n,
      "camvid " + options.split + (options.to_cityscapes ? " (as Cityscapes trainIds)" : "") +
          " in " + root);
}

}  // namespace flowclas::data
