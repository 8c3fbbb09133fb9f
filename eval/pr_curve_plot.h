#ifndef FLOWCLAS_EVAL_PR_CURVE_PLOT_H_
#define FLOWCLAS_EVAL_PR_CURVE_PLOT_H_

// The precision-recall figure: one curve per method or dataset (from PixelMetrics::pr_curve),
// each labelled with its AUPRC and FPR95 (legend in the emptiest corner), plus the dashed
// prevalence line (the precision of a random scorer, anomaly / (anomaly + inlier)) of the first
// series, as the official FlowCLAS figure does.
//
//   cv::Mat png = RenderPrCurve(metrics, "FlowCLAS");         // one series
//   cv::Mat png = RenderPrCurves({{"FlowCLAS", m1}, {"FastFlow", m2}});
//   WriteRgbPng("report/pr_fs_static.png", png);
//
// Axes are recall (x) and precision (y), both [0, 1]. A series whose metrics are undefined is
// listed in the legend with its problem and not drawn.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/pixel_metrics.h"

namespace flowclas::eval {

struct PrSeries {
  std::string label;
  PixelMetrics metrics;
};

struct PrPlotOptions {
  int width = 800;
  int height = 640;
  std::string title = "Precision-recall curve";
  bool show_prevalence = true;
};

cv::Mat RenderPrCurves(const std::vector<PrSeries>& series, const PrPlotOptions& options = {});
cv::Mat RenderPrCurve(const PixelMetrics& metrics, const std::string& label,
                      const PrPlotOptions& options = {});

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_PR_CURVE_PLOT_H_
