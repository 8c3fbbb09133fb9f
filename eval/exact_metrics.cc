#include "eval/exact_metrics.h"

#include <algorithm>
#include <array>
#include <cstring>

#include "graph/parallel.h"

namespace flowclas::eval {

namespace {

// LSD radix sort with 11-bit digits. A pass whose digit is the same for every key is skipped:
// scores in [0, 1] share their top bits, so usually only two passes run.
void RadixSort(std::vector<uint32_t>* keys) {
  constexpr int kBits = 11;
  constexpr uint32_t kBuckets = 1u << kBits;
  std::vector<uint32_t>& a = *keys;
  if (a.size() < 2) return;
  std::vector<uint32_t> buffer(a.size());
  uint32_t* src = a.data();
  uint32_t* dst = buffer.data();
  const size_t n = a.size();
  for (int shift = 0; shift < 32; shift += kBits) {
    std::array<size_t, kBuckets> count{};
    for (size_t i = 0; i < n; ++i) ++count[(src[i] >> shift) & (kBuckets - 1)];
    if (count[(src[0] >> shift) & (kBuckets - 1)] == n) continue;
    size_t sum = 0;
    for (uint32_t b = 0; b < kBuckets; ++b) {
      const size_t c = count[b];
      count[b] = sum;
      sum += c;
    }
    for (size_t i = 0; i < n; ++i) dst[count[(src[i] >> shift) & (kBuckets - 1)]++] = src[i];
    std::swap(src, dst);
  }
  if (src != a.data()) std::memcpy(a.data(), src, n * sizeof(uint32_t));
}

// Geometric growth (x1.5): an exact reserve per image would copy the whole array every image.
void Grow(std::vector<uint32_t>* keys, int64_t extra) {
  const size_t need = keys->size() + static_cast<size_t>(extra);
  if (need > keys->capacity()) keys->reserve(std::max(need, keys->capacity() * 3 / 2));
}

}  // namespace

uint32_t FloatSortKey(float x) {
  if (x == 0.0f) x = 0.0f;  // -0.0 ties with +0.0, as the score comparison says
  uint32_t bits;
  std::memcpy(&bits, &x, sizeof(bits));
  // Negative floats order backwards in their bit patterns: flip all bits; positive ones only need
  // the sign bit set to sort above every negative.
  return (bits & 0x80000000u) ? ~bits : (bits | 0x80000000u);
}

float FloatFromSortKey(uint32_t key) {
  const uint32_t bits = (key & 0x80000000u) ? (key & 0x7fffffffu) : ~key;
  float x;
  std::memcpy(&x, &bits, sizeof(x));
  return x;
}

ExactMetrics::ExactMetrics(const ExactMetricsOptions& options) : options_(options) {}

void ExactMetrics::Add(const cv::Mat& scores, const cv::Mat& labels, const std::string& name) {
  CheckScoresAndLabels(scores, labels, name);
  for (int r = 0; r < scores.rows; ++r) {
    AddValidated(scores.ptr<float>(r), labels.ptr<uint8_t>(r), scores.cols);
  }
}

void ExactMetrics::Add(const float* scores, const uint8_t* labels, int64_t n,
                       const std::string& name) {
  CheckScoresAndLabels(scores, labels, n, name);
  AddValidated(scores, labels, n);
}

void ExactMetrics::AddValidated(const float* scores, const uint8_t* labels, int64_t n) {
  const PixelCounts c = CountPixels(labels, n);
  counts_ += c;
  Grow(&anomaly_keys_, c.anomaly);
  Grow(&inlier_keys_, c.inlier);
  for (int64_t i = 0; i < n; ++i) {
    if (labels[i] == kAnomalyLabel) {
      anomaly_keys_.push_back(FloatSortKey(scores[i]));
    } else if (labels[i] == kInlierLabel) {
      inlier_keys_.push_back(FloatSortKey(scores[i]));
    }
  }
}

int64_t ExactMetrics::StoredBytes() const {
  return static_cast<int64_t>((anomaly_keys_.capacity() + inlier_keys_.capacity()) *
                              sizeof(uint32_t));
}

PixelMetrics ExactMetrics::Compute() {
  PixelMetrics result;
  result.mode = "exact";
  result.counts = counts_;
  result.tpr_target = options_.tpr_target;
  result.problem = UndefinedReason(counts_);
  if (!result.defined()) return result;

  ParallelFor(2, [&](int64_t begin, int64_t end) {
    for (int64_t i = begin; i < end; ++i) RadixSort(i == 0 ? &anomaly_keys_ : &inlier_keys_);
  });

  CurveIntegrator::Options curve_options;
  curve_options.roc_starts_at_origin = true;
  curve_options.tpr_target = options_.tpr_target;
  curve_options.plot_points = options_.plot_points;
  CurveIntegrator curve(counts_.anomaly, counts_.inlier, curve_options);

  // Walk both sorted arrays from their largest key down: every distinct key is one threshold.
  int64_t i = static_cast<int64_t>(anomaly_keys_.size()) - 1;
  int64_t j = static_cast<int64_t>(inlier_keys_.size()) - 1;
  int64_t tps = 0;
  int64_t fps = 0;
  while (i >= 0 || j >= 0) {
    uint32_t key = 0;
    if (i >= 0) key = anomaly_keys_[i];
    if (j >= 0) key = std::max(key, inlier_keys_[j]);
    while (i >= 0 && anomaly_keys_[i] == key) {
      ++tps;
      --i;
    }
    while (j >= 0 && inlier_keys_[j] == key) {
      ++fps;
      --j;
    }
    curve.Add(tps, fps, FloatFromSortKey(key));
  }

  PixelMetrics m = curve.Finish();
  m.mode = result.mode;
  m.counts = result.counts;
  return m;
}

}  // namespace flowclas::eval
