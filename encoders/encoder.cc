#include "encoders/encoder.h"

#include <opencv2/core.hpp>
#include <stdexcept>

namespace flowclas::encoders {

Padding PaddingToMultiple(cv::Size size, int multiple) {
  if (multiple <= 0) throw std::invalid_argument("PaddingToMultiple: multiple must be > 0");
  const cv::Size p = PaddedSize(size, multiple);
  Padding pad;
  const int ph = p.height - size.height, pw = p.width - size.width;
  pad.top = ph / 2;
  pad.bottom = ph - pad.top;
  pad.left = pw / 2;
  pad.right = pw - pad.left;
  return pad;
}

cv::Size PaddedSize(cv::Size size, int multiple) {
  return cv::Size((size.width + multiple - 1) / multiple * multiple,
                  (size.height + multiple - 1) / multiple * multiple);
}

namespace {

cv::Mat PadWith(const cv::Mat& m, const Padding& p, double fill) {
  if (p.top == 0 && p.bottom == 0 && p.left == 0 && p.right == 0) return m;
  cv::Mat out;
  cv::copyMakeBorder(m, out, p.top, p.bottom, p.left, p.right, cv::BORDER_CONSTANT,
                     cv::Scalar::all(fill));
  return out;
}

}  // namespace

cv::Mat PadImage(const cv::Mat& image, const Padding& p) { return PadWith(image, p, 0); }

// 255: the void label (kVoidLabel of data/label_lut.h, which encoders/ may not include), ignored
// by every loss and metric.
cv::Mat PadLabels(const cv::Mat& labels, const Padding& p) { return PadWith(labels, p, 255); }

void CheckBatch(const std::vector<cv::Mat>& images, const std::string& who) {
  if (images.empty()) throw std::invalid_argument(who + ": empty batch");
  for (size_t i = 0; i < images.size(); ++i) {
    if (images[i].type() != CV_8UC3)
      throw std::invalid_argument(who + ": image " + std::to_string(i) + " is not RGB CV_8UC3");
    if (images[i].size() != images[0].size())
      throw std::invalid_argument(
          who + ": image " + std::to_string(i) + " is " + std::to_string(images[i].cols) + "x" +
          std::to_string(images[i].rows) + ", image 0 is " + std::to_string(images[0].cols) + "x" +
          std::to_string(images[0].rows));
  }
}

}  // namespace flowclas::encoders
