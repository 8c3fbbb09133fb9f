#ifndef FLOWCLAS_EVAL_PLOT_CANVAS_H_
#define FLOWCLAS_EVAL_PLOT_CANVAS_H_

// A minimal 2-D plot drawn with OpenCV, the base of the PR-curve and histogram figures: white
// background, a framed plot area with ticks, tick labels, a light grid, axis labels (the y label
// rotated), a title, a legend box, and data drawn in data coordinates, clipped to the plot area.
//
//   PlotFrame frame;
//   frame.title = "Precision-recall";  frame.x_label = "Recall";  frame.y_label = "Precision";
//   PlotCanvas canvas(frame);                       // axes drawn now
//   canvas.Polyline({{0, 1}, {0.5, 0.8}, {1, 0.1}}, kPlotBlue, 2);
//   canvas.Legend({{"FlowCLAS (AUPRC 88.8)", kPlotBlue}}, LegendCorner::kLeastInk);
//   WriteRgbPng("pr.png", canvas.image());
//
// Colours are RGB cv::Scalar; the image is CV_8UC3 RGB.

#include <string>
#include <utility>
#include <vector>

#include <opencv2/core.hpp>

namespace flowclas::eval {

const cv::Scalar kPlotBlue(31, 119, 180);
const cv::Scalar kPlotOrange(255, 127, 14);
const cv::Scalar kPlotRed(214, 39, 40);
const cv::Scalar kPlotGreen(44, 160, 44);
const cv::Scalar kPlotGray(110, 110, 110);
const cv::Scalar kPlotPurple(148, 103, 189);
const cv::Scalar kPlotBrown(140, 86, 75);

// The i-th colour of a figure's series: blue, orange, green, red, gray, purple, brown, then again.
const cv::Scalar& PlotColor(size_t i);

struct PlotFrame {
  int width = 800;
  int height = 600;
  double x_min = 0, x_max = 1;
  double y_min = 0, y_max = 1;
  int x_ticks = 5;  // intervals between tick marks
  int y_ticks = 5;
  std::string title;
  std::string x_label;
  std::string y_label;
  bool grid = true;
  double legend_scale = 1.0;  // the legend's text and spacing (small panels: 0.7)
};

// kLeastInk picks the corner whose legend box would cover the fewest drawn (non-white) pixels.
enum class LegendCorner { kTopLeft, kTopRight, kBottomLeft, kBottomRight, kLeastInk };

class PlotCanvas {
 public:
  explicit PlotCanvas(const PlotFrame& frame);

  // Pixel position (sub-pixel) of a data point.
  cv::Point2d ToPixel(double x, double y) const;

  // A line through data points; dashed draws 10-pixel dashes with 6-pixel gaps.
  void Polyline(const std::vector<cv::Point2d>& points, const cv::Scalar& color, int thickness,
                bool dashed = false);
  // A filled rectangle [x0, x1] x [y_min, y] blended with weight alpha, and its outline.
  void Bar(double x0, double x1, double y, const cv::Scalar& color, double alpha);
  // A framed box listing (label, colour) entries in a corner of the plot area; each entry shows
  // a line swatch, or a filled square (for bars) when filled_swatches. Draw it last.
  void Legend(const std::vector<std::pair<std::string, cv::Scalar>>& entries, LegendCorner corner,
              bool filled_swatches = false);

  const cv::Mat& image() const { return image_; }

 private:
  void DrawAxes();

  PlotFrame frame_;
  cv::Rect area_;  // the plot area in pixels
  cv::Mat image_;
};

// Tick label text: as few decimals as the tick spacing needs ("0.2", "5", "0.05"). From a spacing
// of 1e5 on, every label of the axis has the spacing's power of ten ("25e7", "3e5"), so a large
// value (a loss spike) still fits beside the axis.
std::string TickLabel(double value, double spacing);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_PLOT_CANVAS_H_
