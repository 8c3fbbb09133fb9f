#include "eval/mask_smoothing.h"

#include <algorithm>
#include <numeric>
#include <sstream>
#include <stdexcept>

namespace flowclas::eval {

namespace {

float PairwiseBlock(const float* x, int64_t n) {
  if (n < 8) {
    float res = 0.0f;
    for (int64_t i = 0; i < n; ++i) res += x[i];
    return res;
  }
  if (n <= 128) {
    float r[8];
    for (int j = 0; j < 8; ++j) r[j] = x[j];
    int64_t i = 8;
    for (; i < n - (n % 8); i += 8) {
      for (int j = 0; j < 8; ++j) r[j] += x[i + j];
    }
    float res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
    for (; i < n; ++i) res += x[i];
    return res;
  }
  int64_t n2 = n / 2;
  n2 -= n2 % 8;
  return PairwiseBlock(x, n2) + PairwiseBlock(x + n2, n - n2);
}

}  // namespace

float NumpyPairwiseSum(const float* x, int64_t n) {
  // The reduction hands the pairwise kernel buffers of 8192 elements and adds them in sequence.
  constexpr int64_t kBuffer = 8192;
  float sum = 0.0f;
  for (int64_t b = 0; b < n; b += kBuffer) sum += PairwiseBlock(x + b, std::min(kBuffer, n - b));
  return sum;
}

namespace {

// One mask's update; `where` lists its pixels in row-major order.
void SmoothOneMask(const std::vector<float*>& where, int bins, std::vector<float>* values_buf,
                   std::vector<float>* mode_buf) {
  if (where.empty()) return;
  std::vector<float>& values = *values_buf;
  values.clear();
  for (const float* p : where) values.push_back(*p);
  const auto [lo_it, hi_it] = std::minmax_element(values.begin(), values.end());
  // numpy.linspace in double: e_i = i * step + start, the last edge exactly stop.
  const double start = *lo_it;
  const double stop = *hi_it;
  const double step = (stop - start) / bins;
  std::vector<double> edges(bins + 1);
  for (int i = 0; i < bins; ++i) {
    edges[i] = step == 0 ? (static_cast<double>(i) / bins) * (stop - start) + start
                         : static_cast<double>(i) * step + start;
  }
  edges[bins] = stop;
  // numpy.histogram with explicit edges is a sorted search: bin i counts e_i <= s < e_i+1 and the
  // maximum goes to the last bin; with repeated edges a score lands in the last bin whose left
  // edge is <= it, which is what upper_bound gives.
  std::vector<int64_t> counts(bins, 0);
  for (float v : values) {
    const double x = v;
    const int k =
        x == stop
            ? bins - 1
            : static_cast<int>(std::upper_bound(edges.begin(), edges.end(), x) - edges.begin()) - 1;
    ++counts[k];
  }
  const int k = static_cast<int>(std::max_element(counts.begin(), counts.end()) - counts.begin());
  const float mode_min = static_cast<float>(edges[k]);
  const float mode_max = static_cast<float>(edges[k + 1]);
  std::vector<float>& mode_scores = *mode_buf;
  mode_scores.clear();
  for (float v : values) {
    if (v >= mode_min && v < mode_max) mode_scores.push_back(v);
  }
  if (mode_scores.empty()) return;
  const float sum = NumpyPairwiseSum(mode_scores.data(), static_cast<int64_t>(mode_scores.size()));
  const float mean = static_cast<float>(static_cast<double>(sum) / mode_scores.size());
  for (float* p : where) {
    if (*p < mode_min || *p > mode_max) *p = mean;
  }
}

void CheckScoresAndBins(const cv::Mat* scores, const MaskSmoothingOptions& options) {
  if (scores == nullptr || scores->type() != CV_32FC1) {
    throw std::invalid_argument("score smoothing: the score map must be CV_32FC1");
  }
  if (options.num_bins < 1) throw std::invalid_argument("score smoothing: num_bins must be >= 1");
}

}  // namespace

void SmoothScoresWithMasks(const std::vector<ScoreMask>& masks, cv::Mat* scores,
                           const MaskSmoothingOptions& options) {
  CheckScoresAndBins(scores, options);
  for (const ScoreMask& m : masks) {
    if (m.mask.type() != CV_8UC1 || m.mask.size() != scores->size()) {
      std::ostringstream msg;
      msg << (m.source.empty() ? "mask" : m.source) << ": mask must be CV_8UC1 of the score map's "
          << "size " << scores->cols << "x" << scores->rows << ", got " << m.mask.cols << "x"
          << m.mask.rows << " with " << m.mask.channels() << " channel(s)";
      throw std::invalid_argument(msg.str());
    }
  }
  std::vector<size_t> order(masks.size());
  std::iota(order.begin(), order.end(), 0);
  if (options.sort_by_iou) {
    std::stable_sort(order.begin(), order.end(), [&](size_t a, size_t b) {
      return masks[a].predicted_iou > masks[b].predicted_iou;
    });
  }
  std::vector<float*> where;
  std::vector<float> values;
  std::vector<float> mode_scores;
  for (size_t index : order) {
    const cv::Mat& mask = masks[index].mask;
    where.clear();
    for (int r = 0; r < mask.rows; ++r) {
      const uint8_t* m = mask.ptr<uint8_t>(r);
      float* s = scores->ptr<float>(r);
      for (int c = 0; c < mask.cols; ++c) {
        if (m[c]) where.push_back(s + c);
      }
    }
    SmoothOneMask(where, options.num_bins, &values, &mode_scores);
  }
}

void SmoothScoresWithRegions(const cv::Mat& regions, cv::Mat* scores,
                             const MaskSmoothingOptions& options) {
  CheckScoresAndBins(scores, options);
  if (regions.type() != CV_32SC1 || regions.size() != scores->size()) {
    std::ostringstream msg;
    msg << "SmoothScoresWithRegions: the region map must be CV_32SC1 of the score map's size "
        << scores->cols << "x" << scores->rows << ", got " << regions.cols << "x" << regions.rows;
    throw std::invalid_argument(msg.str());
  }
  // Counting sort of the pixels by region id keeps row-major order inside each region.
  double max_id = -1;
  cv::minMaxLoc(regions, nullptr, &max_id);
  if (max_id < 0) return;
  std::vector<int64_t> offset(static_cast<size_t>(max_id) + 2, 0);
  for (int r = 0; r < regions.rows; ++r) {
    const int* id = regions.ptr<int>(r);
    for (int c = 0; c < regions.cols; ++c) {
      if (id[c] >= 0) ++offset[id[c] + 1];
    }
  }
  for (size_t i = 1; i < offset.size(); ++i) offset[i] += offset[i - 1];
  std::vector<float*> pixels(offset.back());
  std::vector<int64_t> fill(offset.begin(), offset.end() - 1);
  for (int r = 0; r < regions.rows; ++r) {
    const int* id = regions.ptr<int>(r);
    float* s = scores->ptr<float>(r);
    for (int c = 0; c < regions.cols; ++c) {
      if (id[c] >= 0) pixels[fill[id[c]]++] = s + c;
    }
  }
  std::vector<float*> where;
  std::vector<float> values;
  std::vector<float> mode_scores;
  for (size_t k = 0; k + 1 < offset.size(); ++k) {
    where.assign(pixels.begin() + offset[k], pixels.begin() + offset[k + 1]);
    SmoothOneMask(where, options.num_bins, &values, &mode_scores);
  }
}

}  // namespace flowclas::eval
