#include "eval/pixel_labels.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

namespace flowclas::eval {

namespace {

std::string Where(const std::string& name) { return name.empty() ? "scores" : name; }

}  // namespace

void CheckScoresAndLabels(const float* scores, const uint8_t* labels, int64_t n,
                          const std::string& name) {
  for (int64_t i = 0; i < n; ++i) {
    const uint8_t y = labels[i];
    if (y != kInlierLabel && y != kAnomalyLabel && y != kVoidLabel) {
      std::ostringstream msg;
      msg << Where(name) << ": label value " << static_cast<int>(y) << " at pixel " << i
          << " is not 0 (inlier), 1 (anomaly) or 255 (void)";
      throw std::invalid_argument(msg.str());
    }
    if (y != kVoidLabel && std::isnan(scores[i])) {
      std::ostringstream msg;
      msg << Where(name) << ": score at pixel " << i << " is NaN";
      throw std::invalid_argument(msg.str());
    }
  }
}

void CheckScoresAndLabels(const cv::Mat& scores, const cv::Mat& labels, const std::string& name) {
  if (scores.type() != CV_32FC1) {
    throw std::invalid_argument(Where(name) + ": score map must be CV_32FC1 (float, 1 channel)");
  }
  if (labels.type() != CV_8UC1) {
    throw std::invalid_argument(Where(name) + ": label map must be CV_8UC1 (uint8, 1 channel)");
  }
  if (scores.size() != labels.size()) {
    std::ostringstream msg;
    msg << Where(name) << ": score map is " << scores.cols << "x" << scores.rows
        << " but its label map is " << labels.cols << "x" << labels.rows;
    throw std::invalid_argument(msg.str());
  }
  for (int r = 0; r < scores.rows; ++r) {
    const float* s = scores.ptr<float>(r);
    const uint8_t* y = labels.ptr<uint8_t>(r);
    for (int c = 0; c < scores.cols; ++c) {
      if (y[c] != kInlierLabel && y[c] != kAnomalyLabel && y[c] != kVoidLabel) {
        std::ostringstream msg;
        msg << Where(name) << ": label value " << static_cast<int>(y[c]) << " at (x " << c << ", y "
            << r << ") is not 0 (inlier), 1 (anomaly) or 255 (void)";
        throw std::invalid_argument(msg.str());
      }
      if (y[c] != kVoidLabel && std::isnan(s[c])) {
        std::ostringstream msg;
        msg << Where(name) << ": score at (x " << c << ", y " << r << ") is NaN";
        throw std::invalid_argument(msg.str());
      }
    }
  }
}

PixelCounts CountPixels(const uint8_t* labels, int64_t n) {
  PixelCounts c;
  for (int64_t i = 0; i < n; ++i) {
    if (labels[i] == kAnomalyLabel) {
      ++c.anomaly;
    } else if (labels[i] == kInlierLabel) {
      ++c.inlier;
    } else {
      ++c.void_pixels;
    }
  }
  return c;
}

}  // namespace flowclas::eval
