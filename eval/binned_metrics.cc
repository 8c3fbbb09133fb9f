#include "eval/binned_metrics.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <vector>

namespace flowclas::eval {

std::vector<float> TorchLinspace01(int n) {
  if (n < 2) throw std::invalid_argument("TorchLinspace01: needs n >= 2, got " + std::to_string(n));
  const float start = 0.0f;
  const float end = 1.0f;
  const float step = (end - start) / static_cast<float>(n - 1);
  const int halfway = n / 2;
  // torch's vectorised CPU kernel (AVX2: 8 floats per vector, two vectors per loop step): each
  // vector's base is start + step * i (or end - step * (n - 1 - i) from halfway on), evaluated
  // with a fused multiply-add, and its lanes are base + j * step; the tail runs the scalar code.
  constexpr int kLanes = 8;
  const int vectorised = n / (2 * kLanes) * (2 * kLanes);
  std::vector<float> t(n);
  for (int i = 0; i < vectorised; i += kLanes) {
    const float base = i < halfway ? std::fma(step, static_cast<float>(i), start)
                                   : std::fma(-step, static_cast<float>(n - i - 1), end);
    for (int j = 0; j < kLanes; ++j) {
      const float offset = static_cast<float>(j) * step;
      t[i + j] = base + offset;
    }
  }
  for (int i = vectorised; i < n; ++i) {
    const float offset = step * static_cast<float>(i < halfway ? i : n - i - 1);
    t[i] = i < halfway ? start + offset : end - offset;
  }
  return t;
}

float ShiftedSigmoid(float s) {
  auto sigmoid = [](double x) { return 1.0 / (1.0 + std::exp(-x)); };
  return static_cast<float>((sigmoid(s) - 0.5) / (sigmoid(1.0) - 0.5));
}

BinnedMetrics::BinnedMetrics(const BinnedMetricsOptions& options)
    : options_(options), thresholds_(TorchLinspace01(options.num_thresholds)) {
  hist_[0].assign(thresholds_.size(), 0);
  hist_[1].assign(thresholds_.size(), 0);
}

// The largest i with t_i <= s, or -1: a guess from the uniform spacing, then corrected against
// the actual float grid (the rounding of the grid makes the guess off by at most one).
int64_t BinnedMetrics::BinOf(float s) const {
  const int64_t n = static_cast<int64_t>(thresholds_.size());
  if (!(s >= thresholds_[0])) return -1;
  if (s >= thresholds_[n - 1]) return n - 1;
  int64_t i = static_cast<int64_t>(static_cast<double>(s) * (n - 1));
  i = std::clamp<int64_t>(i, 0, n - 1);
  while (i > 0 && thresholds_[i] > s) --i;
  while (i + 1 < n && thresholds_[i + 1] <= s) ++i;
  return i;
}

void BinnedMetrics::Add(const cv::Mat& scores, const cv::Mat& labels, const std::string& name) {
  CheckScoresAndLabels(scores, labels, name);
  bool out_of_range = false;
  for (int r = 0; r < scores.rows && !out_of_range; ++r) {
    const float* s = scores.ptr<float>(r);
    const uint8_t* y = labels.ptr<uint8_t>(r);
    for (int c = 0; c < scores.cols; ++c) {
      if (y[c] != kVoidLabel && !(s[c] >= 0.0f && s[c] <= 1.0f)) {
        out_of_range = true;
        break;
      }
    }
  }
  const bool map = out_of_range && options_.map_out_of_range;
  for (int r = 0; r < scores.rows; ++r) {
    AddValidated(scores.ptr<float>(r), labels.ptr<uint8_t>(r), scores.cols, map);
  }
  ++images_;
  if (map) ++images_mapped_;
}

void BinnedMetrics::Add(const float* scores, const uint8_t* labels, int64_t n,
                        const std::string& name) {
  CheckScoresAndLabels(scores, labels, n, name);
  bool out_of_range = false;
  for (int64_t i = 0; i < n && !out_of_range; ++i) {
    out_of_range = labels[i] != kVoidLabel && !(scores[i] >= 0.0f && scores[i] <= 1.0f);
  }
  const bool map = out_of_range && options_.map_out_of_range;
  AddValidated(scores, labels, n, map);
  ++images_;
  if (map) ++images_mapped_;
}

void BinnedMetrics::AddValidated(const float* scores, const uint8_t* labels, int64_t n, bool map) {
  counts_ += CountPixels(labels, n);
  for (int64_t i = 0; i < n; ++i) {
    if (labels[i] == kVoidLabel) continue;
    const float s = map ? ShiftedSigmoid(scores[i]) : scores[i];
    const int64_t bin = BinOf(s);
    if (bin >= 0) ++hist_[labels[i] == kAnomalyLabel ? 1 : 0][bin];
  }
}

PixelMetrics BinnedMetrics::Compute() const {
  PixelMetrics result;
  result.mode = "binned";
  result.counts = counts_;
  result.tpr_target = options_.tpr_target;
  result.problem = UndefinedReason(counts_);
  if (images_mapped_ > 0) {
    result.note = std::to_string(images_mapped_) + " of " + std::to_string(images_) +
                  " images had scores outside [0, 1] and were sigmoid-mapped";
  }
  if (!result.defined()) return result;

  CurveIntegrator::Options curve_options;
  curve_options.roc_starts_at_origin = false;
  curve_options.tpr_target = options_.tpr_target;
  curve_options.plot_points = options_.plot_points;
  CurveIntegrator curve(counts_.anomaly, counts_.inlier, curve_options);
  // Counts at `score >= t_i` are suffix sums of the per-bin histograms.
  int64_t tps = 0;
  int64_t fps = 0;
  for (int64_t i = static_cast<int64_t>(thresholds_.size()) - 1; i >= 0; --i) {
    tps += hist_[1][i];
    fps += hist_[0][i];
    curve.Add(tps, fps, thresholds_[i]);
  }
  PixelMetrics m = curve.Finish();
  m.mode = result.mode;
  m.counts = result.counts;
  m.note = result.note;
  return m;
}

}  // namespace flowclas::eval
