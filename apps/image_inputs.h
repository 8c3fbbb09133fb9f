#ifndef FLOWCLAS_APPS_IMAGE_INPUTS_H_
#define FLOWCLAS_APPS_IMAGE_INPUTS_H_

// What flowclas_infer reads: image files, a folder of images, or a dataset spec.
//
//   "a.png,b.jpg"          those files
//   "frames/"              every .png/.jpg/.jpeg/.webp/.bmp file in it, sorted by name
//   "smiyc_anomaly:DIR"    a dataset (data/dataset_spec.h): its images, with their labels
//
// Images are decoded by content (data/image_io.h). An empty input is an error naming it.

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "data/dataset.h"

namespace flowclas::apps {

class ImageInputs {
 public:
  explicit ImageInputs(const std::string& spec);
  int64_t size() const;
  // The image (RGB), its labels when a dataset gave them (else empty), and a file-safe name.
  data::Sample Get(int64_t i) const;

 private:
  std::vector<std::string> files_;
  std::shared_ptr<const data::Dataset> dataset_;
};

// "path/to/frame 01.png" -> "frame_01": a name usable as a file stem.
std::string FileStem(const std::string& name);

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_IMAGE_INPUTS_H_
