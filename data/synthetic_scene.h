#ifndef FLOWCLAS_DATA_SYNTHETIC_SCENE_H_
#define FLOWCLAS_DATA_SYNTHETIC_SCENE_H_

// Synthetic road scenes: the built-in data that needs no files, so that every program has a
// default that runs anywhere (and tests have data with exactly known labels).
//
// A scene is painted in layers, each pixel's label written together with its colour:
// sky (gradient; day, dusk or overcast), a skyline of buildings with window grids, trees and
// terrain, a road in perspective towards a vanishing point with dashed lane markings (markings
// are road, as in Cityscapes), sidewalks on both sides, poles and signs, vehicles whose size
// follows their distance, and a strip of ego-vehicle hood at the bottom that is void (255).
// Global light (brightness, colour cast) and sensor noise vary per scene. Classes use Cityscapes
// trainIds (road 0, sidewalk 1, building 2, pole 5, traffic sign 7, vegetation 8, terrain 9,
// sky 10, car 13, truck 14).
//
//   SyntheticSceneOptions opt;                       // 256 x 512
//   Sample s = GenerateRoadScene(seed, opt);         // semantic labels
//   Sample t = GenerateAnomalyScene(seed, opt);      // 0 inlier / 1 anomaly / 255 void
//   OutlierSample o = GenerateOutlierObject(seed);   // 254 object / 0 background
//
// GenerateAnomalyScene paints a road scene and puts 1-3 objects of the *test* family
// (synthetic_shapes.h) on the road and sidewalk, scaled by perspective; GenerateOutlierObject
// draws one object of the *training* family on a textured background, like a COCO photo.
// Each function is a pure function of its seed.

#include <cstdint>

#include "data/dataset.h"
#include "data/outlier_bank.h"

namespace flowclas::data {

struct SyntheticSceneOptions {
  int height = 256;
  int width = 512;
  int max_vehicles = 4;
  bool ego_hood = true;  // void strip at the bottom
  double noise_sigma = 4.0;
};

Sample GenerateRoadScene(uint64_t seed, const SyntheticSceneOptions& options = {});
Sample GenerateAnomalyScene(uint64_t seed, const SyntheticSceneOptions& options = {});
OutlierSample GenerateOutlierObject(uint64_t seed, int height = 240, int width = 320);

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_SYNTHETIC_SCENE_H_
