#include "eval/score_histogram.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <stdexcept>

#include "eval/pixel_labels.h"
#include "eval/plot_canvas.h"

namespace flowclas::eval {

ScoreHistogram::ScoreHistogram(const ScoreHistogramOptions& options) : options_(options) {
  if (options.bins < 1 || !(options.hi > options.lo)) {
    throw std::invalid_argument("ScoreHistogram: needs bins >= 1 and hi > lo");
  }
  counts_[0].assign(options.bins, 0);
  counts_[1].assign(options.bins, 0);
}

void ScoreHistogram::Add(const cv::Mat& scores, const cv::Mat& labels, const std::string& name) {
  CheckScoresAndLabels(scores, labels, name);
  const double scale = options_.bins / (options_.hi - options_.lo);
  for (int r = 0; r < scores.rows; ++r) {
    const float* s = scores.ptr<float>(r);
    const uint8_t* y = labels.ptr<uint8_t>(r);
    for (int c = 0; c < scores.cols; ++c) {
      if (y[c] == kVoidLabel) continue;
      const double v = s[c];
      int64_t b;
      if (v < options_.lo) {
        ++below_;
        b = 0;
      } else if (v > options_.hi) {
        ++above_;
        b = options_.bins - 1;
      } else {
        b = std::min<int64_t>(static_cast<int64_t>((v - options_.lo) * scale), options_.bins - 1);
      }
      ++counts_[y[c] == kAnomalyLabel ? 1 : 0][b];
    }
  }
}

int64_t ScoreHistogram::total(int cls) const {
  return std::accumulate(counts_[cls].begin(), counts_[cls].end(), int64_t{0});
}

cv::Mat RenderScoreHistogram(const ScoreHistogram& histogram, const HistogramPlotOptions& options) {
  const ScoreHistogramOptions& h = histogram.options();
  const double width = (h.hi - h.lo) / h.bins;
  // Densities (unit area per class) and a y range rounded up to a readable tick spacing.
  std::vector<double> density[2];
  double peak = 0;
  for (int cls = 0; cls < 2; ++cls) {
    const int64_t n = histogram.total(cls);
    density[cls].assign(h.bins, 0.0);
    for (int b = 0; b < h.bins; ++b) {
      density[cls][b] = n > 0 ? histogram.counts(cls)[b] / (n * width) : 0.0;
      peak = std::max(peak, density[cls][b]);
    }
  }
  if (peak <= 0) peak = 1;
  const double magnitude = std::pow(10.0, std::floor(std::log10(peak / 5)));
  double step = magnitude;
  for (double f : {1.0, 2.0, 2.5, 5.0, 10.0}) {
    step = f * magnitude;
    if (peak / step <= 5.5) break;
  }
  PlotFrame frame;
  frame.width = options.width;
  frame.height = options.height;
  frame.title = options.title;
  frame.x_label = "Anomaly score";
  frame.y_label = "Density";
  frame.x_min = h.lo;
  frame.x_max = h.hi;
  frame.y_min = 0;
  frame.y_ticks = static_cast<int>(std::ceil(peak * 1.05 / step));
  frame.y_max = frame.y_ticks * step;
  frame.x_ticks = 5;
  PlotCanvas canvas(frame);
  const cv::Scalar colors[2] = {kPlotBlue, kPlotRed};
  for (int cls = 0; cls < 2; ++cls) {
    for (int b = 0; b < h.bins; ++b) {
      if (density[cls][b] > 0) {
        canvas.Bar(h.lo + b * width, h.lo + (b + 1) * width, density[cls][b], colors[cls],
                   options.alpha);
      }
    }
  }
  char inlier[96];
  char anomaly[96];
  std::snprintf(inlier, sizeof(inlier), "inlier (%lld px)",
                static_cast<long long>(histogram.total(0)));
  std::snprintf(anomaly, sizeof(anomaly), "anomaly (%lld px)",
                static_cast<long long>(histogram.total(1)));
  canvas.Legend({{inlier, kPlotBlue}, {anomaly, kPlotRed}}, LegendCorner::kLeastInk,
                /*filled_swatches=*/true);
  return canvas.image().clone();
}

}  // namespace flowclas::eval
