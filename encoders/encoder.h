#ifndef FLOWCLAS_ENCODERS_ENCODER_H_
#define FLOWCLAS_ENCODERS_ENCODER_H_

// Encoder: the frozen feature extractor f_phi of FlowCLAS, behind one interface.
//
//   std::unique_ptr<Encoder> enc = OpenEncoder("builtin");                  // encoder_factory.h
//   Tensor<float> f = enc->Encode({image_a, image_b});   // B x C x H' x W' features
//   // C = enc->channels(); H' = PaddedSize(H) / enc->stride()
//
// Inputs are RGB CV_8UC3 images of one size. An image whose sides are not multiples of
// input_multiple() is first padded up to the next multiple — symmetrically, the top/left getting
// the smaller half, with black pixels (value 0 before normalisation), as the official
// albumentations PadIfNeeded(divisor) does — so the feature grid covers the padded image:
// H' = ceil(H / m) * m / stride. Labels that go with an image are padded the same way with 255
// (PadLabels), so label pixel (y, x) of the padded map sits under feature cell (y / stride,
// x / stride), and ContentRect() tells what to crop from a full-resolution score map.
//
// Encoders are frozen (no gradients) and deterministic; Encode() is safe to call from several
// threads (an implementation that is not internally thread-safe serialises calls).

#include <memory>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

#include "graph/tensor.h"

namespace flowclas::encoders {

struct Padding {
  int top = 0, bottom = 0, left = 0, right = 0;
  // The original image's rectangle inside the padded one.
  cv::Rect ContentRect(cv::Size original) const {
    return cv::Rect(left, top, original.width, original.height);
  }
};

// Padding that brings `size` up to multiples of `multiple` (top/left get floor(pad / 2)).
Padding PaddingToMultiple(cv::Size size, int multiple);
cv::Size PaddedSize(cv::Size size, int multiple);            // `size` rounded up to the multiples
cv::Mat PadImage(const cv::Mat& image, const Padding& p);    // fill 0
cv::Mat PadLabels(const cv::Mat& labels, const Padding& p);  // fill 255

class Encoder {
 public:
  virtual ~Encoder() = default;
  // images: RGB CV_8UC3, all of one size. Returns B x channels() x H' x W'.
  virtual Tensor<float> Encode(const std::vector<cv::Mat>& images) const = 0;
  virtual int channels() const = 0;
  virtual int stride() const = 0;          // input pixels per feature cell
  virtual int input_multiple() const = 0;  // inputs are padded up to this multiple
  virtual std::string name() const = 0;

  // Feature grid size for an input of `size`.
  cv::Size FeatureSize(cv::Size size) const {
    const cv::Size p = PaddedSize(size, input_multiple());
    return cv::Size(p.width / stride(), p.height / stride());
  }
};

// Checks that a batch is non-empty, RGB CV_8UC3 and of one size; throws naming `who`.
void CheckBatch(const std::vector<cv::Mat>& images, const std::string& who);

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_ENCODER_H_
