#ifndef FLOWCLAS_DATA_COCO_OUTLIER_BANK_H_
#define FLOWCLAS_DATA_COCO_OUTLIER_BANK_H_

// The COCO outlier bank of FlowCLAS (and of Meta-OoD, PEBAL, RPL before it), read straight from
// a standard instances_*.json — no pre-generated mask files needed.
//
//   CocoOutlierOptions opt;
//   opt.annotation_file = "/data/coco/annotations/instances_train2017.json";
//   opt.image_dir = "/data/coco/train2017";
//   CocoOutlierBank bank(opt);
//   OutlierSample o = bank.Get(0);   // 254 on every kept object, 0 background, 255 ignored
//
// What is kept (section 8 of flowclas-method.md):
// - Images that show a road-scene class are dropped entirely (the official masks contain none of
//   person, bicycle, car, motorcycle, bus, truck, traffic light, stop sign; `train` is not on the
//   official list). `exclusion` kInstance instead drops only those instances (marked 255).
// - Crowd regions (iscrowd = 1) and instances smaller than min_instance_area pixels are not
//   objects to paste: their pixels become 255 (ignored), so they are neither pasted nor taught as
//   background. Images left with no object are dropped.
// - One sample per image: the union of its kept instances.
// Polygons and RLE (compressed string or uncompressed counts) are decoded (coco_mask.h).
// Malformed JSON, unknown category names in the exclusion list, annotations for unknown images,
// annotations that do not fit their image, and image files whose size differs from the JSON are
// errors naming the file.

#include <cstdint>
#include <string>
#include <vector>

#include "data/outlier_bank.h"

namespace flowclas::data {

// The road-scene classes the official masks leave out.
std::vector<std::string> DefaultCocoExcludedClasses();

struct CocoOutlierOptions {
  std::string annotation_file;  // instances_*.json
  std::string image_dir;        // the folder its file_name entries live in
  // Category names treated as road-scene classes (each must exist in the JSON).
  std::vector<std::string> excluded_classes = DefaultCocoExcludedClasses();
  enum class Exclusion { kImage, kInstance };
  Exclusion exclusion = Exclusion::kImage;  // drop the whole image [official] or the instance
  double min_instance_area = 1024;          // pixels; COCO's own "small object" bound (32^2)
  int min_image_side = 0;                   // drop images whose shorter side is smaller (0: off)
};

class CocoOutlierBank : public OutlierBank {
 public:
  explicit CocoOutlierBank(const CocoOutlierOptions& options);
  int64_t size() const override { return static_cast<int64_t>(images_.size()); }
  OutlierSample Get(int64_t index) const override;
  std::string Describe() const override;

  struct Instance {
    std::vector<std::vector<double>> polygons;  // or
    std::vector<int64_t> rle_counts;            // when is_rle
    bool is_rle = false;
    bool keep = true;  // false: crowd / tiny / excluded class -> painted 255
  };
  struct Image {
    std::string file;
    int height = 0, width = 0;
    std::vector<Instance> instances;
  };
  const std::vector<Image>& images() const { return images_; }

 private:
  CocoOutlierOptions options_;
  std::vector<Image> images_;
  int64_t dropped_images_ = 0;
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_COCO_OUTLIER_BANK_H_
