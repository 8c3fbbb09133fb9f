#ifndef FLOWCLAS_EVAL_BINNED_METRICS_H_
#define FLOWCLAS_EVAL_BINNED_METRICS_H_

// Binned, streaming pixel-level metrics (the ALLO protocol): a fixed threshold grid
// t_i = linspace(0, 1, 5000), a pixel counted at t_i when `score >= t_i`, counts accumulated image
// by image in O(thresholds) memory, whatever the size of the test set.
//
//   BinnedMetrics metrics;                        // 5000 thresholds
//   for (const Frame& f : frames) metrics.Add(f.scores, f.labels, f.name);
//   PixelMetrics m = metrics.Compute();           // m.mode == "binned"
//
// Scores outside [0, 1]: when any valid pixel of an image lies outside [0, 1], that image's scores
// are mapped with m(s) = (sigmoid(s) - sigmoid(0)) / (sigmoid(1) - sigmoid(0)), which keeps 0 and
// 1 fixed and is monotone (so a logit-like score keeps its order); images already in [0, 1] are
// used as they are. The metrics' `note` says how many images were mapped.
//
// The curve (pixel_metrics.h) is the torchmetrics binned one: the thresholds in decreasing order,
// precision 0 where nothing is predicted, the (recall 0, precision 1) endpoint for AUPRC, and no
// extra (0, 0) point on the ROC curve. The grid reproduces torch.linspace(0, 1, n, float32) bit for
// bit as torch's AVX2 CPU kernel computes it (checked against torch 1.13); other torch builds
// (CUDA, AVX-512) can differ in the last bit of some thresholds, which only matters for a score
// within one float step of a threshold.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/pixel_labels.h"
#include "eval/pixel_metrics.h"

namespace flowclas::eval {

struct BinnedMetricsOptions {
  int num_thresholds = 5000;     // linspace(0, 1, num_thresholds), at least 2
  bool map_out_of_range = true;  // sigmoid-map images whose scores leave [0, 1]
  double tpr_target = 0.95;
  int plot_points = 1000;
};

class BinnedMetrics {
 public:
  explicit BinnedMetrics(const BinnedMetricsOptions& options = {});

  void Add(const cv::Mat& scores, const cv::Mat& labels, const std::string& name = "");
  void Add(const float* scores, const uint8_t* labels, int64_t n, const std::string& name = "");

  const PixelCounts& counts() const { return counts_; }
  const std::vector<float>& thresholds() const { return thresholds_; }
  int64_t images_mapped() const { return images_mapped_; }
  int64_t images() const { return images_; }

  PixelMetrics Compute() const;

 private:
  void AddValidated(const float* scores, const uint8_t* labels, int64_t n, bool map);
  int64_t BinOf(float s) const;

  BinnedMetricsOptions options_;
  std::vector<float> thresholds_;
  // hist_[c][i]: pixels of class c (0 inlier, 1 anomaly) whose score is in [t_i, t_i+1).
  std::vector<int64_t> hist_[2];
  PixelCounts counts_;
  int64_t images_ = 0;
  int64_t images_mapped_ = 0;
};

// torch.linspace(0, 1, n) in float32, as described above (n >= 2).
std::vector<float> TorchLinspace01(int n);

// (sigmoid(s) - sigmoid(0)) / (sigmoid(1) - sigmoid(0)), in double, rounded to float.
float ShiftedSigmoid(float s);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_BINNED_METRICS_H_
