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
//
// Errors and bad annotations. A file that is not a COCO instances file — malformed JSON, no
// images / annotations / categories arrays, an image entry without id, file name or a positive
// size within the decoder's pixel limit (MaxImagePixels), an unknown category name in the
// exclusion list — is an error naming the file, as is an image file whose size differs from the
// JSON. The full instances_train2017.json (118k images, 860k annotations) holds a few degenerate
// annotations, so a single bad annotation — a polygon with fewer than three points, a point more
// than 1 px outside its image, an RLE that does not cover its image, a missing field, an unknown
// image id — is skipped and counted: one warning line at load gives the count, the first few
// annotation ids and the first reason (also in Describe()). strict_annotations makes it an error.
// Points up to 1 px outside the image are clipped onto its border (COCO's polygons round outward).
// A skipped annotation of an excluded class still marks its image as showing that class.
//
// The file is parsed as a stream (each annotation is converted and its JSON freed at once) and
// polygons are stored as float, so the full train2017 file loads in seconds with a few hundred MB
// (docs/design-notes.md has the measurement); no mask is rasterised until Get().

#include <cstdint>
#include <istream>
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
  bool strict_annotations = false;          // a bad annotation is an error instead of skipped
};

class CocoOutlierBank : public OutlierBank {
 public:
  explicit CocoOutlierBank(const CocoOutlierOptions& options);
  // The same, reading the JSON from `annotations` (options.annotation_file names it in errors).
  CocoOutlierBank(const CocoOutlierOptions& options, std::istream& annotations);
  int64_t size() const override { return static_cast<int64_t>(images_.size()); }
  OutlierSample Get(int64_t index) const override;
  std::string Describe() const override;

  struct Instance {
    std::vector<float> coords;            // x0, y0, x1, y1, ... of every polygon, concatenated
    std::vector<uint32_t> polygon_ends;   // where each polygon ends in coords; or
    std::vector<uint32_t> rle_counts;     // column-major runs, when is_rle
    bool is_rle = false;
    bool keep = true;  // false: crowd / tiny / excluded class -> painted 255
    int64_t category_id = 0;  // as read
    float area = 0;
    bool crowd = false;
    std::vector<std::vector<double>> Polygons() const;
  };
  struct Image {
    std::string file;
    int height = 0, width = 0;
    std::vector<Instance> instances;
  };
  const std::vector<Image>& images() const { return images_; }
  // Bad annotations skipped at load, and the summary line ("" when none).
  int64_t skipped_annotations() const { return skipped_annotations_; }
  const std::string& skipped_summary() const { return skipped_summary_; }

 private:
  void Load(std::istream& in);

  CocoOutlierOptions options_;
  std::vector<Image> images_;
  int64_t dropped_images_ = 0;
  int64_t skipped_annotations_ = 0;
  std::string skipped_summary_;
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_COCO_OUTLIER_BANK_H_
