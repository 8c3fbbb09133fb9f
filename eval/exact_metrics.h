#ifndef FLOWCLAS_EVAL_EXACT_METRICS_H_
#define FLOWCLAS_EVAL_EXACT_METRICS_H_

// Exact pixel-level metrics over a whole test set: every valid pixel's score is kept, and every
// distinct score value is a threshold (identical scores form one threshold, -0.0 == +0.0).
// This is the torchmetrics `thresholds=None` / scikit-learn computation used on the Cityscapes
// benchmarks (Fishyscapes, SMIYC, Road Anomaly); see pixel_metrics.h for the formulas.
//
//   ExactMetrics metrics;
//   for (const Frame& f : frames) metrics.Add(f.scores, f.labels, f.name);  // CV_32FC1, CV_8UC1
//   PixelMetrics m = metrics.Compute();
//   if (!m.defined()) LOG(WARNING) << m.problem;   // e.g. no anomaly pixel in the set
//
// Memory: 4 bytes per valid pixel (the score as an order-preserving 32-bit key, anomaly and
// inlier pixels in two arrays, so no label is stored), plus a sort buffer as large as the larger
// array during Compute(). 100 frames of 2048 x 1024 (210M pixels) need about 1.7 GB at the peak.
// The sort is an LSD radix sort on the float bit patterns (3 passes of 11 bits, skipping passes
// whose digit is constant), so ties are exact and the cost is linear.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/pixel_labels.h"
#include "eval/pixel_metrics.h"

namespace flowclas::eval {

struct ExactMetricsOptions {
  double tpr_target = 0.95;  // FPR is reported at this TPR
  int plot_points = 1000;    // resolution of the thinned PR curve kept for plots
};

class ExactMetrics {
 public:
  explicit ExactMetrics(const ExactMetricsOptions& options = {});

  // Adds one image; `name` (a file or frame name) prefixes every error. Checks as
  // CheckScoresAndLabels: type, size, NaN and label values.
  void Add(const cv::Mat& scores, const cv::Mat& labels, const std::string& name = "");
  // The same on n flat pixels.
  void Add(const float* scores, const uint8_t* labels, int64_t n, const std::string& name = "");

  const PixelCounts& counts() const { return counts_; }
  // Bytes held by the stored scores now.
  int64_t StoredBytes() const;

  // Sorts the stored scores (in place; Add may be called again afterwards) and integrates the
  // curve. With no anomaly or no inlier pixel, the result is !defined() and `problem` says why.
  PixelMetrics Compute();

 private:
  void AddValidated(const float* scores, const uint8_t* labels, int64_t n);

  ExactMetricsOptions options_;
  PixelCounts counts_;
  std::vector<uint32_t> anomaly_keys_;
  std::vector<uint32_t> inlier_keys_;
};

// The order-preserving key of a float (a < b  <=>  key(a) < key(b); key(-0.0) == key(+0.0)) and
// its inverse. Exposed for tests.
uint32_t FloatSortKey(float x);
float FloatFromSortKey(uint32_t key);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_EXACT_METRICS_H_
