#include "eval/pr_curve_plot.h"

#include <cstdio>
#include <utility>

#include "eval/plot_canvas.h"

namespace flowclas::eval {

cv::Mat RenderPrCurves(const std::vector<PrSeries>& series, const PrPlotOptions& options) {
  PlotFrame frame;
  frame.width = options.width;
  frame.height = options.height;
  frame.title = options.title;
  frame.x_label = "Recall";
  frame.y_label = "Precision";
  frame.x_ticks = 5;
  frame.y_ticks = 5;
  PlotCanvas canvas(frame);
  std::vector<std::pair<std::string, cv::Scalar>> legend;
  for (size_t i = 0; i < series.size(); ++i) {
    const PixelMetrics& m = series[i].metrics;
    const cv::Scalar color = PlotColor(i);
    if (!m.defined()) {
      legend.emplace_back(series[i].label + ": " + m.problem.substr(0, 60), color);
      continue;
    }
    std::vector<cv::Point2d> points;
    points.reserve(m.pr_curve.size());
    for (const PrPoint& p : m.pr_curve) points.emplace_back(p.recall, p.precision);
    canvas.Polyline(points, color, 2);
    char text[160];
    std::snprintf(text, sizeof(text), "%s (AUPRC %.1f, FPR95 %.1f)", series[i].label.c_str(),
                  100 * m.auprc, 100 * m.fpr95);
    legend.emplace_back(text, color);
  }
  if (options.show_prevalence && !series.empty() && series.front().metrics.counts.valid() > 0) {
    const PixelCounts& c = series.front().metrics.counts;
    const double prevalence = static_cast<double>(c.anomaly) / c.valid();
    canvas.Polyline({{0, prevalence}, {1, prevalence}}, kPlotGray, 1, /*dashed=*/true);
    char text[96];
    std::snprintf(text, sizeof(text), "random scorer (precision %.3f)", prevalence);
    legend.emplace_back(text, kPlotGray);
  }
  canvas.Legend(legend, LegendCorner::kLeastInk);
  return canvas.image().clone();
}

cv::Mat RenderPrCurve(const PixelMetrics& metrics, const std::string& label,
                      const PrPlotOptions& options) {
  return RenderPrCurves({{label, metrics}}, options);
}

}  // namespace flowclas::eval
