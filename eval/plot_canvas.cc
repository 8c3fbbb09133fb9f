#include "eval/plot_canvas.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include <opencv2/imgproc.hpp>

namespace flowclas::eval {

namespace {

constexpr int kFont = cv::FONT_HERSHEY_SIMPLEX;
const cv::Scalar kBlack(0, 0, 0);
const cv::Scalar kGrid(225, 225, 225);

cv::Point Round(const cv::Point2d& p) {
  return cv::Point(static_cast<int>(std::lround(p.x)), static_cast<int>(std::lround(p.y)));
}

void CenteredText(cv::Mat* img, const std::string& text, cv::Point center, double scale,
                  int thickness) {
  int baseline = 0;
  const cv::Size size = cv::getTextSize(text, kFont, scale, thickness, &baseline);
  cv::putText(*img, text, cv::Point(center.x - size.width / 2, center.y + size.height / 2), kFont,
              scale, kBlack, thickness, cv::LINE_AA);
}

}  // namespace

const cv::Scalar& PlotColor(size_t i) {
  static const cv::Scalar palette[] = {kPlotBlue, kPlotOrange, kPlotGreen, kPlotRed,
                                       kPlotGray, kPlotPurple, kPlotBrown};
  return palette[i % (sizeof(palette) / sizeof(palette[0]))];
}

std::string TickLabel(double value, double spacing) {
  if (std::fabs(spacing) >= 1e5) {
    const int exponent = static_cast<int>(std::floor(std::log10(std::fabs(spacing))));
    const double unit = std::pow(10.0, exponent);
    if (std::fabs(value) < 1e-12 * unit) return "0";
    return TickLabel(value / unit, spacing / unit) + "e" + std::to_string(exponent);
  }
  int decimals = 0;
  while (decimals < 6 && std::fabs(spacing * std::pow(10.0, decimals) -
                                   std::round(spacing * std::pow(10.0, decimals))) > 1e-6) {
    ++decimals;
  }
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", decimals, std::fabs(value) < 1e-12 ? 0.0 : value);
  return buf;
}

PlotCanvas::PlotCanvas(const PlotFrame& frame) : frame_(frame) {
  if (frame.width < 200 || frame.height < 150 || !(frame.x_max > frame.x_min) ||
      !(frame.y_max > frame.y_min) || frame.x_ticks < 1 || frame.y_ticks < 1) {
    throw std::invalid_argument(
        "PlotCanvas: needs width >= 200, height >= 150, increasing axis "
        "ranges and at least one tick interval");
  }
  const int left = 90, right = 30, top = frame.title.empty() ? 25 : 55, bottom = 75;
  area_ = cv::Rect(left, top, frame.width - left - right, frame.height - top - bottom);
  image_ = cv::Mat(frame.height, frame.width, CV_8UC3, cv::Scalar(255, 255, 255));
  DrawAxes();
}

cv::Point2d PlotCanvas::ToPixel(double x, double y) const {
  const double u = (x - frame_.x_min) / (frame_.x_max - frame_.x_min);
  const double v = (y - frame_.y_min) / (frame_.y_max - frame_.y_min);
  return {area_.x + u * area_.width, area_.y + (1 - v) * area_.height};
}

void PlotCanvas::DrawAxes() {
  const double x_step = (frame_.x_max - frame_.x_min) / frame_.x_ticks;
  const double y_step = (frame_.y_max - frame_.y_min) / frame_.y_ticks;
  for (int i = 0; i <= frame_.x_ticks; ++i) {
    const double x = frame_.x_min + i * x_step;
    const cv::Point p = Round(ToPixel(x, frame_.y_min));
    if (frame_.grid && i > 0 && i < frame_.x_ticks) {
      cv::line(image_, cv::Point(p.x, area_.y), cv::Point(p.x, area_.br().y), kGrid, 1);
    }
    cv::line(image_, p, cv::Point(p.x, p.y + 6), kBlack, 1);
    CenteredText(&image_, TickLabel(x, x_step), cv::Point(p.x, p.y + 20), 0.5, 1);
  }
  for (int i = 0; i <= frame_.y_ticks; ++i) {
    const double y = frame_.y_min + i * y_step;
    const cv::Point p = Round(ToPixel(frame_.x_min, y));
    if (frame_.grid && i > 0 && i < frame_.y_ticks) {
      cv::line(image_, cv::Point(area_.x, p.y), cv::Point(area_.br().x, p.y), kGrid, 1);
    }
    cv::line(image_, cv::Point(p.x - 6, p.y), p, kBlack, 1);
    const std::string text = TickLabel(y, y_step);
    int baseline = 0;
    const cv::Size size = cv::getTextSize(text, kFont, 0.5, 1, &baseline);
    cv::putText(image_, text, cv::Point(p.x - 10 - size.width, p.y + size.height / 2), kFont, 0.5,
                kBlack, 1, cv::LINE_AA);
  }
  cv::rectangle(image_, area_, kBlack, 1);
  if (!frame_.title.empty()) {
    CenteredText(&image_, frame_.title, cv::Point(frame_.width / 2, 27), 0.75, 2);
  }
  if (!frame_.x_label.empty()) {
    CenteredText(&image_, frame_.x_label, cv::Point(area_.x + area_.width / 2, frame_.height - 25),
                 0.6, 1);
  }
  if (!frame_.y_label.empty()) {
    // Draw horizontally on a strip, then rotate it a quarter turn counter-clockwise.
    int baseline = 0;
    const cv::Size size = cv::getTextSize(frame_.y_label, kFont, 0.6, 1, &baseline);
    cv::Mat strip(size.height + baseline + 6, size.width + 6, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::putText(strip, frame_.y_label, cv::Point(3, size.height + 3), kFont, 0.6, kBlack, 1,
                cv::LINE_AA);
    cv::Mat rotated;
    cv::rotate(strip, rotated, cv::ROTATE_90_COUNTERCLOCKWISE);
    const int x = 12;
    const int y = std::max(0, area_.y + area_.height / 2 - rotated.rows / 2);
    if (y + rotated.rows <= image_.rows && x + rotated.cols <= area_.x) {
      rotated.copyTo(image_(cv::Rect(x, y, rotated.cols, rotated.rows)));
    }
  }
}

void PlotCanvas::Polyline(const std::vector<cv::Point2d>& points, const cv::Scalar& color,
                          int thickness, bool dashed) {
  if (points.size() < 2) return;
  cv::Mat layer = image_(area_);
  const cv::Point2d origin(area_.x, area_.y);
  // Fixed-point coordinates (3 fractional bits) keep thin anti-aliased lines smooth.
  constexpr int kShift = 3;
  auto fixed = [&](const cv::Point2d& p) {
    const cv::Point2d q = (ToPixel(p.x, p.y) - origin) * (1 << kShift);
    return cv::Point(static_cast<int>(std::lround(q.x)), static_cast<int>(std::lround(q.y)));
  };
  if (!dashed) {
    std::vector<cv::Point> px;
    px.reserve(points.size());
    for (const cv::Point2d& p : points) px.push_back(fixed(p));
    cv::polylines(layer, std::vector<std::vector<cv::Point>>{px}, false, color, thickness,
                  cv::LINE_AA, kShift);
    return;
  }
  double carried = 0;  // position along the dash pattern (16 px period, 10 px drawn)
  for (size_t i = 0; i + 1 < points.size(); ++i) {
    const cv::Point2d a = ToPixel(points[i].x, points[i].y) - origin;
    const cv::Point2d b = ToPixel(points[i + 1].x, points[i + 1].y) - origin;
    const double length = cv::norm(b - a);
    double t = 0;
    while (t < length) {
      const double phase = std::fmod(carried + t, 16.0);
      const double run =
          phase < 10 ? std::min(10 - phase, length - t) : std::min(16 - phase, length - t);
      if (phase < 10) {
        const cv::Point2d p0 = a + (b - a) * (t / length);
        const cv::Point2d p1 = a + (b - a) * ((t + run) / length);
        cv::line(layer, Round(p0 * (1 << kShift)), Round(p1 * (1 << kShift)), color, thickness,
                 cv::LINE_AA, kShift);
      }
      t += run;
    }
    carried += length;
  }
}

void PlotCanvas::Bar(double x0, double x1, double y, const cv::Scalar& color, double alpha) {
  const cv::Point2d p0 = ToPixel(x0, std::min(std::max(y, frame_.y_min), frame_.y_max));
  const cv::Point2d p1 = ToPixel(x1, frame_.y_min);
  cv::Rect box(cv::Point(static_cast<int>(std::lround(p0.x)), static_cast<int>(std::lround(p0.y))),
               cv::Point(static_cast<int>(std::lround(p1.x)), static_cast<int>(std::lround(p1.y))));
  box &= area_;
  if (box.width <= 0 || box.height <= 0) return;
  cv::Mat roi = image_(box);
  cv::Mat fill(roi.size(), roi.type(), color);
  cv::addWeighted(fill, alpha, roi, 1 - alpha, 0, roi);
  cv::rectangle(image_, box, color * 0.8, 1);
}

void PlotCanvas::Legend(const std::vector<std::pair<std::string, cv::Scalar>>& entries,
                        LegendCorner corner, bool filled_swatches) {
  if (entries.empty()) return;
  const double s = frame_.legend_scale, kScale = 0.5 * s;
  const int kLine = static_cast<int>(std::lround(24 * s)),
            kSwatch = static_cast<int>(std::lround(28 * s)),
            kPad = static_cast<int>(std::lround(10 * s));
  int text_width = 0;
  for (const auto& [label, color] : entries) {
    int baseline = 0;
    text_width = std::max(text_width, cv::getTextSize(label, kFont, kScale, 1, &baseline).width);
  }
  const cv::Size box_size(kPad * 3 + kSwatch + text_width,
                          kPad * 2 + kLine * static_cast<int>(entries.size()) - 6);
  auto place = [&](LegendCorner c) {
    const bool left = c == LegendCorner::kTopLeft || c == LegendCorner::kBottomLeft;
    const bool top = c == LegendCorner::kTopLeft || c == LegendCorner::kTopRight;
    return cv::Point(left ? area_.x + 12 : area_.br().x - 12 - box_size.width,
                     top ? area_.y + 12 : area_.br().y - 12 - box_size.height);
  };
  cv::Point at = place(corner);
  if (corner == LegendCorner::kLeastInk) {
    int least = -1;
    for (LegendCorner c : {LegendCorner::kBottomLeft, LegendCorner::kTopRight,
                           LegendCorner::kBottomRight, LegendCorner::kTopLeft}) {
      cv::Mat gray;
      cv::cvtColor(image_(cv::Rect(place(c), box_size) & area_), gray, cv::COLOR_RGB2GRAY);
      const int ink = cv::countNonZero(gray < 235);
      if (least < 0 || ink < least) {
        least = ink;
        at = place(c);
      }
    }
  }
  const cv::Rect box(at, box_size);
  cv::rectangle(image_, box, cv::Scalar(255, 255, 255), cv::FILLED);
  cv::rectangle(image_, box, kPlotGray, 1);
  for (size_t i = 0; i < entries.size(); ++i) {
    const int y = at.y + kPad + static_cast<int>(std::lround(7 * s)) + kLine * static_cast<int>(i);
    if (filled_swatches) {
      cv::rectangle(image_, cv::Rect(at.x + kPad + 6, y - 8, kSwatch - 12, 16), entries[i].second,
                    cv::FILLED);
    } else {
      cv::line(image_, cv::Point(at.x + kPad, y), cv::Point(at.x + kPad + kSwatch, y),
               entries[i].second, 3, cv::LINE_AA);
    }
    cv::putText(image_, entries[i].first,
                cv::Point(at.x + 2 * kPad + kSwatch, y + static_cast<int>(std::lround(5 * s))),
                kFont, kScale, kBlack, 1, cv::LINE_AA);
  }
}

}  // namespace flowclas::eval
