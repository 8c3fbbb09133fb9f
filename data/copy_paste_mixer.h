#ifndef FLOWCLAS_DATA_COPY_PASTE_MIXER_H_
#define FLOWCLAS_DATA_COPY_PASTE_MIXER_H_

// The copy-paste mixer of Outlier Exposure (flowclas-method.md section 8):
//
//   I_mix = (1 - M) * I_in + M * I_out
//
// with M the pasted object's pixels. One call turns an anomaly-free scene and an outlier sample
// into the two training images of FlowCLAS:
//
// 1. Inlier: horizontal flip with p = 0.5 (and vertical, ALLO), then a uniform random crop of the
//    training size (a scene smaller than that is first padded: image 0, labels 255).
// 2. Outlier "mix" view: the outlier image rescaled by a factor drawn from
//    {.1, .125, .25, .5, .5, .75} (or uniformly from a range), bicubic for the image and nearest
//    for the mask, size int(side * factor); padded symmetrically to at least the training size
//    (image 0, mask 255) and centre-cropped to it.
// 3. The tight box around all 254 pixels of that canvas is cut and pasted at a uniform position
//    of the inlier crop, hard: only the box's 254 pixels are copied. y_mix = 254 there (over any
//    class or void); elsewhere the inlier labels, 255 void included, are kept.
// 4. x_out: the *unscaled* outlier image padded / centre-cropped to the training size, labels
//    254 object, 0 background, 255 padding (and 255 wherever the bank said "ignored").
// ALLO options: ignore_outlier_background (non-object pixels -> 255 in x_out and in the paste
// source), gray_outlier_probability (x_out converted to gray, 3 channels), vflip_probability.
//
//   CopyPasteMixer mixer(CopyPasteOptions{});       // 512 x 1024, official factors
//   std::mt19937_64 rng(SampleSeed(seed, k));
//   MixResult r = mixer.Mix(scene, outlier, rng);   // r.mix_image, r.mix_labels, r.out_*
//
// The result depends only on the inputs and the generator's state, and draws its random numbers
// in a fixed order (flip, vflip, crop y, crop x, factor, paste y, paste x, gray), so a seeded
// run is reproducible everywhere. MixTrace records every decision for tests and debugging.

#include <opencv2/core.hpp>
#include <random>
#include <string>
#include <vector>

#include "data/dataset.h"
#include "data/outlier_bank.h"

namespace flowclas::data {

struct CopyPasteOptions {
  int height = 512;   // training crop
  int width = 1024;
  // Rescale factors of the pasted object, drawn uniformly from the list [official]. A repeated
  // value is drawn more often (0.5 has probability 1/3).
  std::vector<double> scale_factors = {0.1, 0.125, 0.25, 0.5, 0.5, 0.75};
  // Option: draw the factor uniformly from [min_scale, max_scale] instead.
  bool continuous_scale = false;
  double min_scale = 0.1;
  double max_scale = 0.75;
  double hflip_probability = 0.5;  // of the inlier crop
  double vflip_probability = 0.0;  // ALLO: 0.5
  bool ignore_outlier_background = false;  // ALLO: COCO background -> 255
  double gray_outlier_probability = 0.0;   // ALLO: 0.5, x_out only

  // The ALLO configuration: 540 x 960 crops, both flips, backgrounds ignored, gray x_out.
  static CopyPasteOptions Allo();
};

struct MixTrace {
  bool hflip = false, vflip = false;
  cv::Point crop_origin;     // top-left of the crop in the (padded, flipped) inlier image
  double scale = 1.0;        // factor applied to the outlier image for the paste
  cv::Rect object_box;       // tight box of the 254 pixels in the scaled canvas (empty: none)
  cv::Point paste_origin;    // where object_box's top-left lands in the mix
  bool gray_out = false;
};

struct MixResult {
  cv::Mat mix_image;   // CV_8UC3 RGB, height x width
  cv::Mat mix_labels;  // CV_8UC1: inlier ids, 254 pasted, 255 void
  cv::Mat out_image;   // CV_8UC3 RGB, height x width
  cv::Mat out_labels;  // CV_8UC1: 254 object, 0 background, 255 padding / ignored
  MixTrace trace;
  std::string name;    // "<inlier name>+<outlier name>"
};

// Pads symmetrically (top/left get the smaller half) to at least height x width with
// (image_fill, mask_fill), then crops the centre height x width.
void PadAndCenterCrop(const cv::Mat& image, const cv::Mat& mask, int height, int width,
                      cv::Mat* image_out, cv::Mat* mask_out, uint8_t mask_fill = 255);

// The outlier canvas of step 2: rescale by `scale` (bicubic / nearest), then PadAndCenterCrop.
void ScalePadCrop(const cv::Mat& image, const cv::Mat& mask, double scale, int height, int width,
                  cv::Mat* image_out, cv::Mat* mask_out);

// Tight box around the pixels equal to `value` (empty rect when there are none).
cv::Rect TightBox(const cv::Mat& mask, uint8_t value);

class CopyPasteMixer {
 public:
  explicit CopyPasteMixer(const CopyPasteOptions& options);
  MixResult Mix(const Sample& inlier, const OutlierSample& outlier, std::mt19937_64& rng) const;
  const CopyPasteOptions& options() const { return options_; }

 private:
  CopyPasteOptions options_;
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_COPY_PASTE_MIXER_H_
