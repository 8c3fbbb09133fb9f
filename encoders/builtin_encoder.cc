#include "encoders/builtin_encoder.h"

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace flowclas::encoders {
namespace {

// Exact 8 x 8 cell means (INTER_AREA with an integer factor averages whole cells).
cv::Mat Pool(const cv::Mat& m, cv::Size cells) {
  cv::Mat out;
  cv::resize(m, out, cells, 0, 0, cv::INTER_AREA);
  return out;
}

cv::Mat Std(const cv::Mat& x, cv::Size cells) {
  const cv::Mat mean = Pool(x, cells);
  const cv::Mat sq = Pool(x.mul(x), cells);
  cv::Mat var = sq - mean.mul(mean);
  cv::max(var, 0.0, var);
  cv::Mat s;
  cv::sqrt(var, s);
  return s;
}

cv::Mat Affine(const cv::Mat& m, double a, double b) {
  cv::Mat out;
  m.convertTo(out, CV_32F, a, b);
  return out;
}

}  // namespace

std::vector<cv::Mat> BuiltinEncoder::EncodeOne(const cv::Mat& img) const {
  if (img.rows % kStride || img.cols % kStride)
    throw std::invalid_argument("BuiltinEncoder: padded input must be a multiple of 8");
  const cv::Size cells(img.cols / kStride, img.rows / kStride);
  cv::Mat rgb;
  img.convertTo(rgb, CV_32FC3, 1.0 / 255.0);
  std::vector<cv::Mat> c;
  cv::split(rgb, c);
  cv::Mat lab, hsv, gray;
  cv::cvtColor(rgb, lab, cv::COLOR_RGB2Lab);  // float: L 0..100, a/b about -128..127
  cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV);  // float: H 0..360, S 0..1, V 0..1
  cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
  std::vector<cv::Mat> l, h;
  cv::split(lab, l);
  cv::split(hsv, h);

  cv::Mat gx, gy, mag;
  cv::Sobel(gray, gx, CV_32F, 1, 0, 3);
  cv::Sobel(gray, gy, CV_32F, 0, 1, 3);
  cv::magnitude(gx, gy, mag);
  const cv::Mat d1 = cv::abs(gx + gy) * (1 / std::sqrt(2.0));
  const cv::Mat d2 = cv::abs(gx - gy) * (1 / std::sqrt(2.0));

  std::vector<cv::Mat> f;
  f.reserve(kChannels);
  for (int k = 0; k < 3; ++k) f.push_back(Affine(Pool(c[k], cells), 2, -1));
  f.push_back(Affine(Pool(l[0], cells), 1 / 50.0, -1));
  f.push_back(Affine(Pool(l[1], cells), 1 / 50.0, 0));
  f.push_back(Affine(Pool(l[2], cells), 1 / 50.0, 0));
  for (int k = 0; k < 3; ++k) f.push_back(Affine(Std(c[k], cells), 4, -0.5));
  f.push_back(Affine(Std(gray, cells), 4, -0.5));
  f.push_back(Affine(Pool(mag, cells), 1, -0.5));
  f.push_back(Affine(Pool(cv::abs(gx), cells), 1, -0.3));
  f.push_back(Affine(Pool(cv::abs(gy), cells), 1, -0.3));
  f.push_back(Affine(Pool(d1, cells), 1, -0.3));
  f.push_back(Affine(Pool(d2, cells), 1, -0.3));
  for (double sigma : {1.0, 2.0, 4.0}) {
    cv::Mat blur, log;
    cv::GaussianBlur(gray, blur, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
    cv::Laplacian(blur, log, CV_32F, 1);
    f.push_back(Affine(Pool(cv::abs(log), cells), 10 * sigma * sigma, -0.5));
  }
  cv::Mat strong;
  cv::threshold(mag, strong, 0.5, 1.0, cv::THRESH_BINARY);
  f.push_back(Affine(Pool(strong, cells), 2, -1));
  f.push_back(Affine(Pool(h[1], cells), 2, -1));
  cv::Mat hc(h[0].size(), CV_32F), hs(h[0].size(), CV_32F);
  for (int r = 0; r < hc.rows; ++r) {
    const float* hp = h[0].ptr<float>(r);
    const float* sp = h[1].ptr<float>(r);
    float* cp = hc.ptr<float>(r);
    float* snp = hs.ptr<float>(r);
    for (int x = 0; x < hc.cols; ++x) {
      const float a = hp[x] * static_cast<float>(M_PI / 180.0);
      cp[x] = sp[x] * std::cos(a);
      snp[x] = sp[x] * std::sin(a);
    }
  }
  f.push_back(Pool(hc, cells) * 2);
  f.push_back(Pool(hs, cells) * 2);
  // Quadrants: 4 x 4 means at stride 4, compared with the cell's mean.
  const cv::Mat q = Pool(gray, cv::Size(cells.width * 2, cells.height * 2));
  const cv::Mat cell_gray = Pool(gray, cells);
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      cv::Mat m(cells, CV_32F);
      for (int r = 0; r < cells.height; ++r)
        for (int x = 0; x < cells.width; ++x)
          m.at<float>(r, x) = 4 * (q.at<float>(2 * r + dy, 2 * x + dx) - cell_gray.at<float>(r, x));
      f.push_back(m);
    }
  // Context at two ranges on the cell grid.
  for (double sigma : {2.0, 6.0})
    for (int k : {3, 4, 5, 10}) {
      cv::Mat blur;
      cv::GaussianBlur(f[k], blur, cv::Size(), sigma, sigma, cv::BORDER_REFLECT);
      f.push_back(blur);
    }
  if (static_cast<int>(f.size()) != kChannels)
    throw std::logic_error("BuiltinEncoder: channel count mismatch");
  return f;
}

Tensor<float> BuiltinEncoder::Encode(const std::vector<cv::Mat>& images) const {
  CheckBatch(images, "builtin encoder");
  const Padding pad = PaddingToMultiple(images[0].size(), kStride);
  const cv::Size fs = FeatureSize(images[0].size());
  Tensor<float> out(Shape{static_cast<int64_t>(images.size()), kChannels, fs.height, fs.width});
  for (size_t b = 0; b < images.size(); ++b) {
    const std::vector<cv::Mat> f = EncodeOne(PadImage(images[b], pad));
    for (int k = 0; k < kChannels; ++k)
      for (int r = 0; r < fs.height; ++r) {
        const float* src = f[k].ptr<float>(r);
        std::copy(src, src + fs.width, &out.at(static_cast<int64_t>(b), k, r, 0));
      }
  }
  return out;
}

}  // namespace flowclas::encoders
