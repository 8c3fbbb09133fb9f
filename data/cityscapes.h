#ifndef FLOWCLAS_DATA_CITYSCAPES_H_
#define FLOWCLAS_DATA_CITYSCAPES_H_

// Cityscapes reader, in Cityscapes' own layout:
//
//   ROOT/leftImg8bit/<split>/<city>/<name>_leftImg8bit.png
//   ROOT/gtFine/<split>/<city>/<name>_gtFine_labelTrainIds.png   (trainIds 0..18, 255 void)
//   ROOT/gtFine/<split>/<city>/<name>_gtFine_labelIds.png        (the 34 raw ids)
//
//   auto ds = OpenCityscapes("/data/cityscapes", {.split = "train"});
//   Sample s = ds->Get(0);   // s.labels in trainIds 0..18 / 255, s.name "aachen_000000_000019"
//
// By default the trainIds files are read when present and the raw labelIds are converted
// otherwise (road=7 -> 0, ..., bicycle=33 -> 18, every other id -> 255), so a checkout without
// the cityscapesscripts conversion still works. A frame whose label is missing is an error that
// names the expected file.

#include <memory>
#include <string>

#include "data/dataset.h"

namespace flowclas::data {

constexpr int kCityscapesNumClasses = 19;

// Cityscapes trainIds, for readers that map other datasets onto them.
enum CityscapesTrainId : int {
  kRoad = 0, kSidewalk, kBuilding, kWall, kFence, kPole, kTrafficLight, kTrafficSign,
  kVegetation, kTerrain, kSky, kPerson, kRider, kCar, kTruck, kBus, kTrain, kMotorcycle, kBicycle
};

// The names of trainIds 0..18.
const char* CityscapesClassName(int train_id);

struct CityscapesOptions {
  std::string split = "train";  // train, val or test
  enum class Labels { kAuto, kTrainIds, kLabelIds };
  Labels labels = Labels::kAuto;  // which gtFine file to read (kAuto: trainIds if present)
};

// Raw labelIds (0..33, and 255 for the -1 "license plate" id saved as 8 bits) -> trainIds.
LabelLut CityscapesLabelIdsToTrainIds();

std::unique_ptr<Dataset> OpenCityscapes(const std::string& root,
                                        const CityscapesOptions& options = {});

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_CITYSCAPES_H_
