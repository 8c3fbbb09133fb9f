#ifndef FLOWCLAS_DATA_ANOMALY_BENCHMARKS_H_
#define FLOWCLAS_DATA_ANOMALY_BENCHMARKS_H_

// Readers for the public anomaly-segmentation benchmarks. Every one yields kAnomaly labels:
// 0 inlier, 1 anomaly, 255 void; a stored value the benchmark does not define is an error
// naming the file and the value.
//
// Each accepts the layout its own release uses and the one evaluation repositories (PEBAL, RPL,
// SynBoost, ...) redistribute it in: ROOT/images/ (or original/) beside ROOT/labels_masks/ (or
// labels/), paired by file stem.
//
//   Fishyscapes Lost&Found / Static   IMAGES/<n>.{png,jpg,webp} + MASKS/<n>.png or <n>_labels.png
//                                                                         0, 1, 255 as stored
//                                     (Fishyscapes itself ships only TFDS records, no folders)
//   Road Anomaly                      ROOT/frames/<n>.jpg + ROOT/frames/<n>.labels/labels_semantic.png
//                                     (the original release), or IMAGES/<n>.jpg + MASKS/<n>.png
//                                     0 -> 0, 1 and 2 -> 1 (anomaly), 255 kept
//   SMIYC AnomalyTrack / ObstacleTrack ROOT/images/<n>.* + ROOT/labels_masks/<n>_labels_semantic.png
//                                     (the official release) or MASKS/<n>.png; a ROOT that holds
//                                     dataset_AnomalyTrack/ or dataset_ObstacleTrack/ is entered
//                                                                         0, 1, 255 as stored
//
//   auto fs = OpenFishyscapes("/data/fishyscapes_static", FishyscapesVariant::kStatic);
//   auto ra = OpenRoadAnomaly("/data/RoadAnomaly");
//   auto ot = OpenSmiyc("/data/smiyc_ro21_val", SmiycTrack::kObstacle);
//
// Images are decoded by content: the SMIYC AnomalyTrack ".png" files are JPEG bytes.

#include <memory>
#include <string>

#include "data/dataset.h"

namespace flowclas::data {

enum class FishyscapesVariant { kLostAndFound, kStatic };
enum class SmiycTrack { kAnomaly, kObstacle };

std::unique_ptr<Dataset> OpenFishyscapes(const std::string& root, FishyscapesVariant variant);
std::unique_ptr<Dataset> OpenRoadAnomaly(const std::string& root);
std::unique_ptr<Dataset> OpenSmiyc(const std::string& root, SmiycTrack track);

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_ANOMALY_BENCHMARKS_H_
