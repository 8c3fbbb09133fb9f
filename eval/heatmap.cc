#include "eval/heatmap.h"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>
#include <vector>

#include "eval/pixel_labels.h"

namespace flowclas::eval {

namespace {

std::string SizeText(const cv::Mat& m) {
  return std::to_string(m.cols) + "x" + std::to_string(m.rows);
}

}  // namespace

cv::Mat RenderHeatmapOverlay(const cv::Mat& image, const cv::Mat& scores, const cv::Mat& labels,
                             const HeatmapOptions& options) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 3 && image.channels() != 1)) {
    throw std::invalid_argument("RenderHeatmapOverlay: image must be CV_8UC3 (RGB) or CV_8UC1");
  }
  if (scores.type() != CV_32FC1 || scores.size() != image.size()) {
    throw std::invalid_argument(
        "RenderHeatmapOverlay: score map must be CV_32FC1 of the image's "
        "size " +
        SizeText(image) + ", got " + SizeText(scores));
  }
  if (!labels.empty() && (labels.type() != CV_8UC1 || labels.size() != image.size())) {
    throw std::invalid_argument(
        "RenderHeatmapOverlay: label map must be CV_8UC1 of the image's "
        "size " +
        SizeText(image) + ", got " + SizeText(labels));
  }
  cv::Mat rgb;
  if (image.channels() == 1) {
    cv::cvtColor(image, rgb, cv::COLOR_GRAY2RGB);
  } else {
    rgb = image;
  }

  float lo = options.lo;
  float hi = options.hi;
  if (!(lo < hi)) {
    lo = INFINITY;
    hi = -INFINITY;
    for (int r = 0; r < scores.rows; ++r) {
      const float* s = scores.ptr<float>(r);
      for (int c = 0; c < scores.cols; ++c) {
        if (std::isfinite(s[c])) {
          lo = std::min(lo, s[c]);
          hi = std::max(hi, s[c]);
        }
      }
    }
    if (!(lo < hi)) hi = lo + 1.0f;
    if (!std::isfinite(lo)) {
      lo = 0.0f;
      hi = 1.0f;
    }
  }
  cv::Mat level(scores.size(), CV_8UC1);
  for (int r = 0; r < scores.rows; ++r) {
    const float* s = scores.ptr<float>(r);
    uint8_t* l = level.ptr<uint8_t>(r);
    for (int c = 0; c < scores.cols; ++c) {
      const float t = std::isnan(s[c]) ? 0.0f : (s[c] - lo) / (hi - lo);
      l[c] = static_cast<uint8_t>(std::lround(255.0f * std::clamp(t, 0.0f, 1.0f)));
    }
  }
  cv::Mat colored_bgr;
  cv::applyColorMap(level, colored_bgr, options.colormap);
  cv::Mat colored;
  cv::cvtColor(colored_bgr, colored, cv::COLOR_BGR2RGB);

  cv::Mat out(rgb.size(), CV_8UC3);
  const double a = options.alpha;
  for (int r = 0; r < out.rows; ++r) {
    const cv::Vec3b* im = rgb.ptr<cv::Vec3b>(r);
    const cv::Vec3b* co = colored.ptr<cv::Vec3b>(r);
    const uint8_t* y = labels.empty() ? nullptr : labels.ptr<uint8_t>(r);
    cv::Vec3b* o = out.ptr<cv::Vec3b>(r);
    for (int c = 0; c < out.cols; ++c) {
      if (y != nullptr && y[c] == kVoidLabel) {
        const bool hatch = ((r + c) % 12) < 2;
        for (int k = 0; k < 3; ++k) {
          const int v = (im[c][k] + options.void_color[k]) / 2;
          o[c][k] = static_cast<uint8_t>(hatch ? v / 2 : v);
        }
      } else {
        for (int k = 0; k < 3; ++k) {
          o[c][k] = cv::saturate_cast<uint8_t>((1 - a) * im[c][k] + a * co[c][k]);
        }
      }
    }
  }
  if (!labels.empty() && options.outline_anomaly) {
    const cv::Mat anomaly = labels == kAnomalyLabel;
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(anomaly, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    const cv::Vec3b& oc = options.outline_color;
    cv::drawContours(out, contours, -1, cv::Scalar(oc[0], oc[1], oc[2]), options.outline_thickness,
                     cv::LINE_8);
  }
  return out;
}

}  // namespace flowclas::eval
