#ifndef FLOWCLAS_ENCODERS_BUILTIN_ENCODER_H_
#define FLOWCLAS_ENCODERS_BUILTIN_ENCODER_H_

// BuiltinEncoder: a weight-free, hand-made feature extractor at stride 8 for the synthetic
// default, so that training runs with no model file at all.
//
// It is a BASELINE, not a substitute for a pretrained backbone: it sees colour, edges and
// texture in a small neighbourhood, but no objects — the whole point of FlowCLAS's frozen
// foundation-model features is semantics this encoder does not have. Use it to check that the
// pipeline trains and that the flow separates what these statistics can separate.
//
// Per 8 x 8 cell (exact cell averages, so an image and its shifted copy by 8 px give shifted
// features), kChannels = 34 channels:
//   0-2   mean R, G, B                      3-5   mean CIE Lab (L/100, a/100, b/100)
//   6-8   std of R, G, B                    9     std of gray
//   10    mean gradient magnitude (Sobel)   11-14 oriented edge energy at 0, 90, 45, 135 deg
//   15-17 mean |LoG| at sigma 1, 2, 4       18    fraction of strong-edge pixels
//   19    mean saturation                   20-21 saturation-weighted hue (cos, sin)
//   22-25 quadrant means of gray minus the cell mean (layout inside the cell, at stride 4)
//   26-29 context, Gaussian sigma = 2 cells: Lab means and gradient magnitude
//   30-33 context, Gaussian sigma = 6 cells: the same
// Values are affinely scaled to roughly [-1, 1] with fixed constants (no data-dependent
// statistics: the flow's Actnorm standardises them). Deterministic and thread-safe.
//
//   BuiltinEncoder enc;
//   Tensor<float> f = enc.Encode({rgb});   // 1 x 34 x H/8 x W/8 (after padding to 8)

#include "encoders/encoder.h"

namespace flowclas::encoders {

class BuiltinEncoder : public Encoder {
 public:
  static constexpr int kChannels = 34;
  static constexpr int kStride = 8;

  Tensor<float> Encode(const std::vector<cv::Mat>& images) const override;
  int channels() const override { return kChannels; }
  int stride() const override { return kStride; }
  int input_multiple() const override { return kStride; }
  std::string name() const override { return "builtin"; }

  // The features of one padded image, as kChannels CV_32F maps of H/8 x W/8.
  std::vector<cv::Mat> EncodeOne(const cv::Mat& padded_rgb) const;
};

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_BUILTIN_ENCODER_H_
