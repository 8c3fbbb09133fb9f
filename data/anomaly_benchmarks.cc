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

// The first of `names` that is a folder under root ("" when none is).
fs::path FirstDir(const fs::path& root, const std::vector<std::string>& names) {
  for (const std::string& n : names)
    if (IsDir(root / n)) return root / n;
  return {};
}

// Images and masks side by side, the layout evaluation repositories distribute every benchmark in:
// images/ (or original/) + labels_masks/ (or labels/), paired by file stem.
bool HasImagesAndMasks(const fs::path& root) {
  return !FirstDir(root, {"images", "original"}).empty() &&
         !FirstDir(root, {"labels_masks", "labels"}).empty();
}

std::unique_ptr<Dataset> OpenImagesAndMasks(const fs::path& root, const std::string& what,
                                            const std::vector<std::string>& suffixes,
                                            const LabelLut& lut, const std::string& hint) {
  RequireDirectory(root.string(), what, hint);
  const fs::path images = FirstDir(root, {"images", "original"});
  const fs::path labels = FirstDir(root, {"labels_masks", "labels"});
  if (images.empty() || labels.empty())
    throw std::runtime_error(what + ": " + root.string() + " has no " +
                             (images.empty() ? "images/ (or original/)"
                                             : "labels_masks/ (or labels/)") +
                             " folder; " + hint);
  auto entries = PairByStem(images.string(), labels.string(), suffixes, what);
  return std::make_unique<FileListDataset>(std::move(entries), lut, LabelKind::kAnomaly, 2,
                                           what + " in " + root.string());
}

}  // namespace

std::unique_ptr<Dataset> OpenFishyscapes(const std::string& root, FishyscapesVariant variant) {
  const std::string what = variant == FishyscapesVariant::kStatic ? "fishyscapes static"
                                                                  : "fishyscapes lost&found";
  return OpenImagesAndMasks(root, what, {".png", "_labels.png"},
                            LabelLut::Identity({0, 1, kVoidLabel}),
                            "expected images/ (or original/) and labels_masks/ (or labels/)");
}

std::unique_ptr<Dataset> OpenRoadAnomaly(const std::string& root) {
  // Both layouts store 0 inlier, 2 (or 1) anomaly, 255 void.
  LabelLut lut = LabelLut::Identity({0, 1, kVoidLabel});
  lut.Map(2, kAnomalyLabel);
  const std::string hint =
      "expected frames/<n>.jpg with frames/<n>.labels/labels_semantic.png (the original release) "
      "or images/<n>.jpg with labels_masks/<n>.png";
  const fs::path frames = fs::path(root) / "frames";
  if (!IsDir(frames) && HasImagesAndMasks(root))
    return OpenImagesAndMasks(root, "road anomaly", {".png", "_labels_semantic.png"}, lut, hint);
  RequireDirectory(frames.string(), "road anomaly", hint);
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
  if (entries.empty())
    throw std::runtime_error("road anomaly: no image in " + frames.string() + "; " + hint);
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
  return OpenImagesAndMasks(dir, what, {".png", "_labels_semantic.png"},
                            LabelLut::Identity({0, 1, kVoidLabel}),
                            "expected images/ and labels_masks/ (<n>.png or "
                            "<n>_labels_semantic.png, the official release)");
}

}  // namespace flowclas::data
