// Fuzz target: COCO instances JSON (data/coco_outlier_bank.h): the streaming parse, images,
// categories, annotations with polygons and both RLE forms, bad-annotation skipping and the
// filters. No image file is opened (Get() is not called); instead every kept instance's mask is
// rasterised as Get() would, which checks that what the loader accepted really fits its image.

#include <sstream>

#include "data/coco_mask.h"
#include "data/coco_outlier_bank.h"
#include "data/image_io.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace flowclas::data;
  // Masks are allocated at the declared image size: keep one execution small.
  static const bool init = [] {
    SetMaxImagePixels(1 << 16);
    return true;
  }();
  (void)init;
  CocoOutlierOptions o;
  o.annotation_file = "fuzz.json";
  o.image_dir = ".";
  o.min_instance_area = 4;
  o.excluded_classes = {};  // categories need not exist
  o.strict_annotations = size > 0 && data[0] == ' ';  // a leading space: strict mode
  std::istringstream in(flowclas::fuzz::Text(data, size));
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const CocoOutlierBank bank(o, in);
    (void)bank.Describe();
    for (const CocoOutlierBank::Image& im : bank.images()) {
      for (const CocoOutlierBank::Instance& inst : im.instances) {
        if (inst.is_rle)
          (void)DecodeRle(std::vector<int64_t>(inst.rle_counts.begin(), inst.rle_counts.end()),
                          im.height, im.width, "fuzz");
        else
          (void)RasterizePolygons(inst.Polygons(), im.height, im.width, "fuzz");
      }
    }
  });
  return 0;
}
