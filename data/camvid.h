#ifndef FLOWCLAS_DATA_CAMVID_H_
#define FLOWCLAS_DATA_CAMVID_H_

// CamVid reader (the SegNet release): ROOT/<split>/<name>.{png,jpg} with labels in
// ROOT/<split>annot/<name>.png, 11 classes — 0 Sky, 1 Building, 2 Pole, 3 Road, 4 Pavement,
// 5 Tree, 6 SignSymbol, 7 Fence, 8 Car, 9 Pedestrian, 10 Bicyclist — and 11 = void.
//
//   auto ds = OpenCamVid("/data/camvid", {.split = "train"});                 // ids 0..10, 255
//   auto cs = OpenCamVid("/data/camvid", {.split = "val", .to_cityscapes = true});  // trainIds
//
// Void (11, and 255 if a copy already uses it) becomes 255. With to_cityscapes the classes are
// mapped to Cityscapes trainIds (Sky -> sky, Building -> building, Pole -> pole, Road -> road,
// Pavement -> sidewalk, Tree -> vegetation, SignSymbol -> traffic sign, Fence -> fence,
// Car -> car, Pedestrian -> person, Bicyclist -> rider) and num_classes() is 19, so a model
// trained on Cityscapes ids can use CamVid frames; CamVid has no wall/terrain/truck/... pixels.

#include <memory>
#include <string>

#include "data/dataset.h"

namespace flowclas::data {

constexpr int kCamVidNumClasses = 11;
constexpr int kCamVidVoid = 11;

struct CamVidOptions {
  std::string split = "train";  // train, val or test
  bool to_cityscapes = false;   // map the 11 classes to Cityscapes trainIds
};

// CamVid class i -> Cityscapes trainId.
int CamVidToCityscapes(int camvid_class);

std::unique_ptr<Dataset> OpenCamVid(const std::string& root, const CamVidOptions& options = {});

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_CAMVID_H_
