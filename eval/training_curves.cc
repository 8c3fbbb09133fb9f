#include "eval/training_curves.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "eval/plot_canvas.h"

namespace flowclas::eval {

namespace {

// The panels in figure order; Add() fills them, empty ones are dropped at the end.
class Panels {
 public:
  Panels() {
    for (const char* title :
         {"loss", "L_ml", "L_con, L_ce, L_Lovasz", "learning rate", "segmentation weights' scale",
          "contrastive N", "log10 |g|, all", "log10 |g|, flow", "log10 |g|, heads", "cosine, all",
          "cosine, flow", "cosine, heads"})
      panels_.push_back({title, {}});
  }

  // A finite number `value` at `step` on the panel's series `label` (anything else is skipped).
  void Add(const std::string& title, const std::string& label, int64_t step,
           const nlohmann::json& value, bool log10 = false) {
    if (!value.is_number()) return;
    double v = value.get<double>();
    if (log10) v = v > 0 ? std::log10(v) : NAN;
    if (!std::isfinite(v)) return;
    CurvePanel& panel = *std::find_if(panels_.begin(), panels_.end(),
                                      [&](const CurvePanel& p) { return p.title == title; });
    auto series = std::find_if(panel.series.begin(), panel.series.end(),
                               [&](const CurveSeries& s) { return s.label == label; });
    if (series == panel.series.end()) series = panel.series.insert(series, {label, {}});
    series->points.emplace_back(static_cast<double>(step), v);
  }

  // Drops the series that are 0 at every step (the log's terms a mode does not have), then the
  // panels left without a series.
  std::vector<CurvePanel> Take() {
    for (CurvePanel& p : panels_)
      p.series.erase(std::remove_if(p.series.begin(), p.series.end(),
                                    [](const CurveSeries& s) {
                                      return std::all_of(
                                          s.points.begin(), s.points.end(),
                                          [](const cv::Point2d& q) { return q.y == 0; });
                                    }),
                     p.series.end());
    panels_.erase(std::remove_if(panels_.begin(), panels_.end(),
                                 [](const CurvePanel& p) { return p.series.empty(); }),
                  panels_.end());
    return std::move(panels_);
  }

 private:
  std::vector<CurvePanel> panels_;
};

// A range around [lo, hi] with round ends, divided into about `ticks` intervals of 1, 2 or 5
// x 10^k (so that TickLabel prints them briefly).
struct Axis {
  double min, max;
  int ticks;
};
Axis NiceAxis(double lo, double hi, int ticks) {
  if (!(hi > lo)) {
    const double pad = lo == 0 ? 1.0 : 0.05 * std::fabs(lo);
    lo -= pad, hi += pad;
  }
  const double raw = (hi - lo) / ticks, unit = std::pow(10.0, std::floor(std::log10(raw)));
  const double step = raw <= unit       ? unit
                      : raw <= 2 * unit ? 2 * unit
                      : raw <= 5 * unit ? 5 * unit
                                        : 10 * unit;
  const double min = std::floor(lo / step) * step, max = std::ceil(hi / step) * step;
  return {min, max, std::max(1, static_cast<int>(std::lround((max - min) / step)))};
}

// `colours`: each series label's colour, the same in every panel.
cv::Mat RenderPanel(const CurvePanel& panel, int width, int height,
                    const std::map<std::string, size_t>& colours) {
  double x_lo = INFINITY, x_hi = -INFINITY, y_lo = INFINITY, y_hi = -INFINITY;
  for (const CurveSeries& s : panel.series)
    for (const cv::Point2d& p : s.points)
      x_lo = std::min(x_lo, p.x), x_hi = std::max(x_hi, p.x), y_lo = std::min(y_lo, p.y),
      y_hi = std::max(y_hi, p.y);
  const bool cosine = panel.title.rfind("cosine", 0) == 0;
  const Axis x = NiceAxis(x_lo, x_hi, 4);
  const Axis y = cosine ? Axis{-1, 1, 4} : NiceAxis(y_lo, y_hi, 4);
  PlotFrame frame;
  frame.width = width;
  frame.height = height;
  frame.x_min = x.min, frame.x_max = x.max, frame.x_ticks = x.ticks;
  frame.y_min = y.min, frame.y_max = y.max, frame.y_ticks = y.ticks;
  frame.title = panel.title;
  frame.x_label = "step";
  frame.legend_scale = 0.7;
  PlotCanvas canvas(frame);
  std::vector<std::pair<std::string, cv::Scalar>> legend;
  for (const CurveSeries& s : panel.series) {
    // A single point (one diagnosed step) is drawn as a dot.
    std::vector<cv::Point2d> points = s.points;
    if (points.size() == 1) points.push_back(points.front());
    const cv::Scalar& colour = PlotColor(panel.series.size() > 1 ? colours.at(s.label) : 0);
    canvas.Polyline(points, colour, 2);
    legend.emplace_back(s.label, colour);
  }
  // One series is named by its panel's title, except a cosine: the title does not say between
  // which two terms (on the heads, often only one pair has gradients on both).
  if (panel.series.size() > 1 || cosine) canvas.Legend(legend, LegendCorner::kLeastInk);
  return canvas.image();
}

}  // namespace

std::vector<CurvePanel> ReadTrainingCurves(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot read");
  Panels panels;
  int64_t line_number = 0, steps = 0;
  for (std::string line; std::getline(in, line);) {
    ++line_number;
    const nlohmann::json r = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (!r.is_object() || !r.contains("step") || !r["step"].is_number_integer())
      throw std::runtime_error(path + ":" + std::to_string(line_number) +
                               ": not a JSON object with an integer \"step\" (a torn line, or "
                               "not a flowclas_train log?)");
    const int64_t step = r["step"];
    ++steps;
    panels.Add("loss", "total", step, r.value("loss", nlohmann::json()));
    panels.Add("L_ml", "L_ml", step, r.value("ml", nlohmann::json()));
    for (const char* key : {"con", "ce", "lovasz"})  // named as in the diagnostics' panels
      panels.Add("L_con, L_ce, L_Lovasz", key, step, r.value(key, nlohmann::json()));
    panels.Add("learning rate", "lr", step, r.value("lr", nlohmann::json()));
    panels.Add("segmentation weights' scale", "x w_ce, w_Lovasz", step,
               r.value("seg_scale", nlohmann::json()));
    panels.Add("contrastive N", "N", step, r.value("n", nlohmann::json()));
    panels.Add("log10 |g|, all", "total", step, r.value("grad_norm", nlohmann::json()), true);
    if (!r.contains("diagnostics") || !r["diagnostics"].is_object()) continue;
    const nlohmann::json& d = r["diagnostics"];
    for (const auto& [group, name] :
         {std::pair{"all", "all"}, {"flow", "flow"}, {"heads", "heads"}}) {
      if (d.contains("grad_norm") && d["grad_norm"].contains(group))
        for (const auto& [term, v] : d["grad_norm"][group].items())
          panels.Add(std::string("log10 |g|, ") + name, term, step, v, true);
      if (d.contains("cosine") && d["cosine"].contains(group))
        for (const auto& [pair, v] : d["cosine"][group].items())
          panels.Add(std::string("cosine, ") + name, pair, step, v);
    }
  }
  if (steps == 0) throw std::runtime_error(path + ": no steps logged");
  return panels.Take();
}

cv::Mat RenderTrainingCurves(const std::vector<CurvePanel>& panels, const CurvesOptions& options) {
  cv::Mat figure(options.height, options.width, CV_8UC3, cv::Scalar(255, 255, 255));
  if (panels.empty()) return figure;
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(panels.size()))));
  const int rows = static_cast<int>((panels.size() + cols - 1) / cols);
  const int cell_w = options.width / cols, cell_h = options.height / rows;
  // A panel of one series draws it in the first colour; the others' series take the palette in
  // order of first appearance, so that a term has one colour in every panel with a legend.
  std::map<std::string, size_t> colours;
  for (const CurvePanel& p : panels)
    for (const CurveSeries& s : p.series)
      if (p.series.size() > 1) colours.emplace(s.label, colours.size());
  for (size_t i = 0; i < panels.size(); ++i) {
    const int col = static_cast<int>(i) % cols, row = static_cast<int>(i) / cols;
    RenderPanel(panels[i], cell_w, cell_h, colours)
        .copyTo(figure(cv::Rect(col * cell_w, row * cell_h, cell_w, cell_h)));
  }
  return figure;
}

}  // namespace flowclas::eval
