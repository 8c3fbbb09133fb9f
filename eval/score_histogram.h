#ifndef FLOWCLAS_EVAL_SCORE_HISTOGRAM_H_
#define FLOWCLAS_EVAL_SCORE_HISTOGRAM_H_

// Inlier and anomaly score distributions over a test set, accumulated image by image in
// O(bins) memory, and their figure (the paper's "score distribution" plot): two overlaid,
// semi-transparent histograms, each normalised to unit area (a density), so a well-separating
// model shows the anomaly mass near 1 and the inlier mass near 0 whatever the class imbalance.
//
//   ScoreHistogram hist;                                // 100 bins over [0, 1]
//   for (const Frame& f : frames) hist.Add(f.scores, f.labels, f.name);
//   WriteRgbPng("report/scores.png", RenderScoreHistogram(hist, {"FS Static"}));
//
// Bin b covers [lo + b w, lo + (b + 1) w), w = (hi - lo) / bins, the last bin closed; scores
// outside [lo, hi] go to the end bins and are counted in below()/above(). Void pixels are skipped.

#include <cstdint>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace flowclas::eval {

struct ScoreHistogramOptions {
  double lo = 0.0;
  double hi = 1.0;
  int bins = 100;
};

class ScoreHistogram {
 public:
  explicit ScoreHistogram(const ScoreHistogramOptions& options = {});

  // Checks as CheckScoresAndLabels (pixel_labels.h).
  void Add(const cv::Mat& scores, const cv::Mat& labels, const std::string& name = "");

  const ScoreHistogramOptions& options() const { return options_; }
  // counts(0): inlier, counts(1): anomaly, one entry per bin.
  const std::vector<int64_t>& counts(int cls) const { return counts_[cls]; }
  int64_t total(int cls) const;
  int64_t below() const { return below_; }
  int64_t above() const { return above_; }

 private:
  ScoreHistogramOptions options_;
  std::vector<int64_t> counts_[2];
  int64_t below_ = 0;
  int64_t above_ = 0;
};

struct HistogramPlotOptions {
  std::string title = "Anomaly score distribution";
  int width = 800;
  int height = 560;
  double alpha = 0.45;  // bar opacity
};

cv::Mat RenderScoreHistogram(const ScoreHistogram& histogram,
                             const HistogramPlotOptions& options = {});

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_SCORE_HISTOGRAM_H_
