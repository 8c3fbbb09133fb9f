#include "data/dataset_spec.h"

#include <filesystem>
#include <stdexcept>

#include "data/anomaly_benchmarks.h"
#include "data/camvid.h"
#include "data/cityscapes.h"
#include "data/coco_outlier_bank.h"
#include "data/concat_dataset.h"
#include "data/folder_dataset.h"
#include "data/synthetic_dataset.h"

namespace flowclas::data {

namespace fs = std::filesystem;

namespace {

void NeedPath(const ParsedSpec& p, const SpecOptions& o) {
  if (p.path.empty()) o.Fail("needs a path: " + p.kind + ":DIR");
}

std::unique_ptr<Dataset> OpenOneDataset(const std::string& spec) {
  const ParsedSpec p = ParseSpec(spec);
  SpecOptions o(p, spec);
  std::unique_ptr<Dataset> ds;
  if (p.kind == "cityscapes") {
    NeedPath(p, o);
    CityscapesOptions c;
    c.split = o.Str("split", "train");
    const std::string labels = o.Str("labels", "auto");
    if (labels == "auto") c.labels = CityscapesOptions::Labels::kAuto;
    else if (labels == "trainids") c.labels = CityscapesOptions::Labels::kTrainIds;
    else if (labels == "labelids") c.labels = CityscapesOptions::Labels::kLabelIds;
    else o.Fail("labels must be auto, trainids or labelids");
    o.Done();
    ds = OpenCityscapes(p.path, c);
  } else if (p.kind == "camvid") {
    NeedPath(p, o);
    CamVidOptions c;
    c.split = o.Str("split", "train");
    const std::string map = o.Str("map", "");
    if (map == "cityscapes") c.to_cityscapes = true;
    else if (!map.empty()) o.Fail("map must be cityscapes");
    o.Done();
    ds = OpenCamVid(p.path, c);
  } else if (p.kind == "folder") {
    NeedPath(p, o);
    o.Done();
    ds = OpenFolderDataset(p.path);
  } else if (p.kind == "fishyscapes_laf" || p.kind == "fishyscapes_static") {
    NeedPath(p, o);
    o.Done();
    ds = OpenFishyscapes(p.path, p.kind == "fishyscapes_static" ? FishyscapesVariant::kStatic
                                                                : FishyscapesVariant::kLostAndFound);
  } else if (p.kind == "road_anomaly") {
    NeedPath(p, o);
    o.Done();
    ds = OpenRoadAnomaly(p.path);
  } else if (p.kind == "smiyc_anomaly" || p.kind == "smiyc_obstacle") {
    NeedPath(p, o);
    o.Done();
    ds = OpenSmiyc(p.path, p.kind == "smiyc_anomaly" ? SmiycTrack::kAnomaly : SmiycTrack::kObstacle);
  } else if (p.kind == "synthetic") {
    SyntheticDatasetOptions s;
    const std::string split = p.path.empty() ? "train" : p.path;
    if (split == "train") s.split = SyntheticSplit::kTrain;
    else if (split == "val") s.split = SyntheticSplit::kVal;
    else if (split == "test") s.split = SyntheticSplit::kTest;
    else o.Fail("synthetic split must be train, val or test");
    s.size = o.Int("size", -1);
    s.seed = static_cast<uint64_t>(o.Int("seed", 0));
    s.scene.height = static_cast<int>(o.Int("height", s.scene.height));
    s.scene.width = static_cast<int>(o.Int("width", s.scene.width));
    o.Done();
    ds = std::make_unique<SyntheticDataset>(s);
  } else {
    o.Fail("unknown dataset kind \"" + p.kind +
           "\" (cityscapes, camvid, folder, fishyscapes_laf, fishyscapes_static, road_anomaly, "
           "smiyc_anomaly, smiyc_obstacle, synthetic)");
  }
  return ds;
}

}  // namespace

std::unique_ptr<Dataset> OpenDataset(const std::string& spec) {
  if (spec.find('+') == std::string::npos) return OpenOneDataset(spec);
  std::vector<std::unique_ptr<Dataset>> parts;
  size_t begin = 0;
  while (true) {
    const size_t plus = spec.find('+', begin);
    const std::string part = spec.substr(begin, plus == std::string::npos ? plus : plus - begin);
    if (part.empty()) throw std::runtime_error("dataset spec \"" + spec + "\": empty part around '+'");
    parts.push_back(OpenOneDataset(part));
    if (plus == std::string::npos) break;
    begin = plus + 1;
  }
  return std::make_unique<ConcatDataset>(std::move(parts));
}

std::unique_ptr<OutlierBank> OpenOutlierBank(const std::string& spec) {
  const ParsedSpec p = ParseSpec(spec);
  SpecOptions o(p, spec);
  if (p.kind == "coco") {
    NeedPath(p, o);
    const std::string split = o.Str("split", "train");
    CocoOutlierOptions c;
    c.annotation_file = o.Str(
        "ann", (fs::path(p.path) / "annotations" / ("instances_" + split + "2017.json")).string());
    c.image_dir = o.Str("images", (fs::path(p.path) / (split + "2017")).string());
    c.min_instance_area = o.Real("min_area", c.min_instance_area);
    c.strict_annotations = o.Int("strict", 0) != 0;
    const std::string excl = o.Str("exclusion", "image");
    if (excl == "image") c.exclusion = CocoOutlierOptions::Exclusion::kImage;
    else if (excl == "instance") c.exclusion = CocoOutlierOptions::Exclusion::kInstance;
    else o.Fail("exclusion must be image or instance");
    o.Done();
    return std::make_unique<CocoOutlierBank>(c);
  }
  if (p.kind == "synthetic") {
    SyntheticOutlierOptions s;
    s.size = o.Int("size", s.size);
    s.seed = static_cast<uint64_t>(o.Int("seed", 0));
    s.height = static_cast<int>(o.Int("height", s.height));
    s.width = static_cast<int>(o.Int("width", s.width));
    o.Done();
    return std::make_unique<SyntheticOutlierBank>(s);
  }
  o.Fail("unknown outlier bank kind \"" + p.kind + "\" (coco, synthetic)");
}

}  // namespace flowclas::data
