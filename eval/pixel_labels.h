#ifndef FLOWCLAS_EVAL_PIXEL_LABELS_H_
#define FLOWCLAS_EVAL_PIXEL_LABELS_H_

// The label convention every metric of this library reads, and the checks on a (scores, labels)
// pair before any pixel is counted.
//
// Benchmark labels (Fishyscapes, SMIYC, Road Anomaly after remapping, ALLO) hold
//   0   inlier   (negative class)
//   1   anomaly  (positive class)
//   255 void     (excluded from every metric)
// Any other value is an error: it usually means a semantic label map (trainIds) was passed where
// an anomaly mask was expected, and silently counting it would bias every number.
//
//   CheckScoresAndLabels(scores, labels, "fs_static/0001");  // throws on size/type/value errors
//   PixelCounts c = CountPixels(labels);                     // {anomaly, inlier, void}
//
// Scores are CV_32FC1 score maps (higher = more anomalous), labels CV_8UC1, same size.

#include <cstdint>
#include <string>

#include <opencv2/core.hpp>

namespace flowclas::eval {

constexpr uint8_t kInlierLabel = 0;
constexpr uint8_t kAnomalyLabel = 1;
constexpr uint8_t kVoidLabel = 255;

// Pixel counts over an evaluated set; void pixels are counted but never scored.
struct PixelCounts {
  int64_t anomaly = 0;
  int64_t inlier = 0;
  int64_t void_pixels = 0;

  int64_t valid() const { return anomaly + inlier; }
  PixelCounts& operator+=(const PixelCounts& o) {
    anomaly += o.anomaly;
    inlier += o.inlier;
    void_pixels += o.void_pixels;
    return *this;
  }
};

// Throws std::invalid_argument naming `name` when scores are not CV_32FC1, labels not CV_8UC1,
// their sizes differ, a valid pixel's score is NaN, or a label is not 0, 1 or 255 (the message
// names the first bad value and its (x, y)).
void CheckScoresAndLabels(const cv::Mat& scores, const cv::Mat& labels, const std::string& name);

// Same checks on flat arrays of n pixels (no size to compare).
void CheckScoresAndLabels(const float* scores, const uint8_t* labels, int64_t n,
                          const std::string& name);

// Counts of 1, 0 and 255 labels (values already checked).
PixelCounts CountPixels(const uint8_t* labels, int64_t n);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_PIXEL_LABELS_H_
