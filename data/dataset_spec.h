#ifndef FLOWCLAS_DATA_DATASET_SPEC_H_
#define FLOWCLAS_DATA_DATASET_SPEC_H_

// Opening datasets and outlier banks from one spec string, as programs take them on the command
// line:  KIND[,key=value...][:PATH]
//
//   cityscapes:DIR                    Cityscapes train (options split=, labels=auto|trainids|labelids)
//   camvid:DIR                        CamVid train, 11 classes (split=, map=cityscapes)
//   folder:DIR                        images/ + labels/ + dataset.json (folder_dataset.h)
//   fishyscapes_laf:DIR               Fishyscapes Lost&Found (images/ + labels_masks/ or labels/)
//   fishyscapes_static:DIR            Fishyscapes Static
//   road_anomaly:DIR                  Road Anomaly (frames/)
//   smiyc_anomaly:DIR                 SMIYC AnomalyTrack (images/ + labels_masks/)
//   smiyc_obstacle:DIR                SMIYC ObstacleTrack
//   synthetic:train | :val | :test    built-in scenes (size=, seed=, height=, width=)
//   SPEC+SPEC[+...]                   the sets one after another (concat_dataset.h), e.g.
//                                     camvid,map=cityscapes:DIR1+cityscapes:DIR2 (so no '+' in paths)
//
//   coco:DIR                          COCO outliers: DIR/annotations/instances_<split>2017.json and
//                                     DIR/<split>2017/ (split=train|val, ann=FILE, images=DIR,
//                                     min_area=PIXELS, exclusion=image|instance, strict=1: a bad
//                                     annotation is an error instead of skipped and counted)
//   synthetic                         built-in outlier objects (size=, seed=, height=, width=)
//
//   auto train = OpenDataset("camvid,map=cityscapes:/data/camvid");
//   auto bank = OpenOutlierBank("coco,split=val:/data/coco_tiny");
//
// An unknown kind or option, a malformed value or a layout that is not what the kind claims is a
// std::runtime_error that quotes the spec.

#include <map>
#include <memory>
#include <string>

#include "data/dataset.h"
#include "data/outlier_bank.h"
#include "graph/spec_text.h"

namespace flowclas::data {

std::unique_ptr<Dataset> OpenDataset(const std::string& spec);
std::unique_ptr<OutlierBank> OpenOutlierBank(const std::string& spec);

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_DATASET_SPEC_H_
