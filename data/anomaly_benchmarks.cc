#include "data/anomaly_benchmarks.h"

#include <filesystem>
#include <stdexcept>

#include "data/folder_dataset.h"

namespace flowclas::data {

namespace fs = std::filesystem;

namespace {

bool IsDir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

// images/ + labels_masks/ (or labels/), the layout shared by Fishyscapes and SMIYC.
std::unique_ptr<Dataset> OpenImagesAndMasks(const fs::path& root, const std::string& what,
                                            const std::vector<std::string>& suffixes) {
  const std::string hint = "expected images/ and labels_masks/ (or labels/)";
  RequireDirectory(root.string(), what, hint);
  RequireDirectory((root / "images").string(), what, hint);
  fs::path labels = root / "labels_masks";
  if (!IsDir(labels)) labels = root / "labels";
  RequireDirectory(labels.string(), what, hint);
  auto entries = PairByStem((root / "images").string(), labels.string(), suffixes, what);
  return std::make_unique<FileListDataset>(std::move(entries),
                                           LabelLut::Identity({0, 1, kVoidLabel}),
                                           LabelKind::kAnomaly, 2, what + " in " + root.string());
}

}  // namespace

std::unique_ptr<Dataset> OpenFishyscapes(const std::string& root, FishyscapesVariant variant) {
  const std::string what = variant == FishyscapesVariant::kStatic ? "fishyscapes static"
                                                                  : "fishyscapes lost&found";
  return OpenImagesAndMasks(root, what, {".png"});
}

std::unique_ptr<Dataset> OpenRoadAnomaly(const std::string& root) {
  const fs::path frames = fs::path(root) / "frames";
  RequireDirectory(frames.string(), "road anomaly",
                   "expected frames/<n>.jpg and frames/<n>.labels/labels_semantic.png");
  std::vector<FileEntry> entries;
  for (const std::string& path : ListFiles(frames.string())) {
    const std::string ext = fs::path(path).extension().string();
    if (ext != ".jpg" && ext != ".png" && ext != ".webp") continue;
    const std::string stem = fs::path(path).stem().string();
    const std::string label = (frames / (stem + ".labels") / "labels_semantic.png").string();
    if (!fs::exists(label))
      throw std::runtime_error("road anomaly: missing label " + label + " for image " + path);
    entries.push_back({path, label, stem});
  }
  LabelLut lut = LabelLut::Identity({0, 1, kVoidLabel});
  lut.Map(2, kAnomalyLabel);
  return std::make_unique<FileListDataset>(std::move(entries), lut, LabelKind::kAnomaly, 2,
                                           "road anomaly in " + root);
}

std::unique_ptr<Dataset> OpenSmiyc(const std::string& root, SmiycTrack track) {
  const std::string sub =
      track == SmiycTrack::kAnomaly ? "dataset_AnomalyTrack" : "dataset_ObstacleTrack";
  fs::path dir = root;
  if (IsDir(dir / sub)) dir /= sub;
  const std::string what =
      track == SmiycTrack::kAnomaly ? "smiyc anomaly track" : "smiyc obstacle track";
  return OpenImagesAndMasks(dir, what, {".png", "_labels_semantic.png"});
}

}  // namespace flowclas::data
