#ifndef FLOWCLAS_EVAL_HEATMAP_H_
#define FLOWCLAS_EVAL_HEATMAP_H_

// A score map as a picture: the scores through a colormap, blended over the image, with void
// pixels greyed out and hatched and the ground-truth anomaly outlined.
//
//   cv::Mat overlay = RenderHeatmapOverlay(rgb, scores, labels);   // CV_8UC3 RGB
//   WriteRgbPng("out/0001_heatmap.png", overlay);
//
// Per pixel: c = colormap((s - lo) / (hi - lo)) (clamped to [0, 1]); out = (1 - alpha) * image +
// alpha * c; a void pixel (label 255) is instead (image + gray) / 2 with a diagonal hatch; pixels
// on the border of the label-1 region are drawn in the outline colour. `labels` may be empty (no
// void, no outline). With lo >= hi the range is taken from the finite scores of the image.

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace flowclas::eval {

struct HeatmapOptions {
  float lo = 0.0f;                      // score drawn at the colormap's low end
  float hi = 1.0f;                      // ... and at its high end; lo >= hi: automatic
  int colormap = cv::COLORMAP_INFERNO;  // any cv::ColormapTypes
  double alpha = 0.6;                   // weight of the colour over the image
  cv::Vec3b void_color{128, 128, 128};  // RGB
  bool outline_anomaly = true;
  cv::Vec3b outline_color{0, 255, 255};  // RGB (cyan)
  int outline_thickness = 2;
};

// image: CV_8UC3 RGB (or CV_8UC1 gray); scores: CV_32FC1 of the same size; labels: empty or
// CV_8UC1 of the same size. Throws std::invalid_argument naming the mismatch.
cv::Mat RenderHeatmapOverlay(const cv::Mat& image, const cv::Mat& scores, const cv::Mat& labels,
                             const HeatmapOptions& options = {});

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_HEATMAP_H_
