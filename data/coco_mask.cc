#include "data/coco_mask.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

namespace flowclas::data {

std::vector<int64_t> ParseRleString(const std::string& s, const std::string& what) {
  // Seven 5-bit groups hold 35 bits, |value| < 2^34: more than any image's pixel count. Longer
  // counts are refused before they are shifted past bit 63.
  constexpr int kMaxGroups = 7;
  constexpr int64_t kMaxCount = int64_t{1} << 40;
  std::vector<int64_t> counts;
  size_t p = 0;
  while (p < s.size()) {
    uint64_t x = 0;
    int k = 0;
    bool more = true;
    while (more) {
      if (p >= s.size()) throw std::runtime_error(what + ": RLE string ends inside a count");
      if (k == kMaxGroups) throw std::runtime_error(what + ": RLE count too long");
      const int c = static_cast<int>(static_cast<unsigned char>(s[p])) - 48;
      if (c < 0 || c > 63)
        throw std::runtime_error(what + ": invalid character in RLE string");
      x |= static_cast<uint64_t>(c & 0x1f) << (5 * k);
      more = (c & 0x20) != 0;
      ++p;
      ++k;
      if (!more && (c & 0x10))  // sign-extend a negative value
        x |= ~uint64_t{0} << (5 * k);
    }
    int64_t v = static_cast<int64_t>(x);
    if (counts.size() > 2) v += counts[counts.size() - 2];
    if (v < -kMaxCount || v > kMaxCount)
      throw std::runtime_error(what + ": RLE count out of range");
    counts.push_back(v);
  }
  return counts;
}

std::string EncodeRleString(const std::vector<int64_t>& counts) {
  std::string s;
  for (size_t i = 0; i < counts.size(); ++i) {
    int64_t x = counts[i];
    if (i > 2) x -= counts[i - 2];
    bool more = true;
    while (more) {
      int c = static_cast<int>(x & 0x1f);
      x >>= 5;  // arithmetic shift keeps the sign
      more = (c & 0x10) ? x != -1 : x != 0;
      if (more) c |= 0x20;
      s.push_back(static_cast<char>(c + 48));
    }
  }
  return s;
}

cv::Mat DecodeRle(const std::vector<int64_t>& counts, int height, int width,
                  const std::string& what) {
  if (height <= 0 || width <= 0) throw std::runtime_error(what + ": RLE size must be positive");
  const int64_t n = int64_t{height} * width;
  int64_t total = 0;
  for (int64_t c : counts) {
    if (c < 0) throw std::runtime_error(what + ": negative RLE run");
    if (c > n - total)  // also keeps the sum from overflowing
      throw std::runtime_error(what + ": RLE runs cover more than the mask's " +
                               std::to_string(n) + " pixels (annotation does not fit the image)");
    total += c;
  }
  if (total != n)
    throw std::runtime_error(what + ": RLE runs cover " + std::to_string(total) +
                             " pixels but the mask has " + std::to_string(n) +
                             " (annotation does not fit the image)");
  // Fill column-major into a W x H buffer, then transpose to H x W.
  cv::Mat t(width, height, CV_8UC1);
  uint8_t* data = t.ptr<uint8_t>();
  int64_t at = 0;
  uint8_t v = 0;
  for (int64_t c : counts) {
    std::fill(data + at, data + at + c, v);
    at += c;
    v = 1 - v;
  }
  return t.t();
}

std::vector<int64_t> EncodeRle(const cv::Mat& mask) {
  cv::Mat t = mask.t();
  t = t.isContinuous() ? t : t.clone();
  const uint8_t* d = t.ptr<uint8_t>();
  std::vector<int64_t> counts;
  uint8_t v = 0;
  int64_t run = 0;
  for (int64_t i = 0; i < static_cast<int64_t>(t.total()); ++i) {
    const uint8_t b = d[i] ? 1 : 0;
    if (b != v) {
      counts.push_back(run);
      run = 0;
      v = b;
    }
    ++run;
  }
  counts.push_back(run);
  return counts;
}

cv::Mat RasterizePolygons(const std::vector<std::vector<double>>& polygons, int height, int width,
                          const std::string& what) {
  constexpr double kTolerance = 0.5;
  cv::Mat mask = cv::Mat::zeros(height, width, CV_8UC1);
  std::vector<double> xs;
  for (const auto& poly : polygons) {
    if (poly.size() < 6 || poly.size() % 2 != 0)
      throw std::runtime_error(what + ": polygon needs an even number (>= 6) of coordinates");
    for (size_t i = 0; i < poly.size(); i += 2) {
      const double x = poly[i], y = poly[i + 1];
      if (!std::isfinite(x) || !std::isfinite(y) || x < -kTolerance || y < -kTolerance ||
          x > width + kTolerance || y > height + kTolerance)
        throw std::runtime_error(what + ": polygon point (" + std::to_string(x) + ", " +
                                 std::to_string(y) + ") lies outside the " +
                                 std::to_string(width) + "x" + std::to_string(height) + " image");
    }
    // Scanline fill sampling pixel centres (c + 0.5, r + 0.5), even-odd rule, half-open edges:
    // an axis-aligned integer rectangle gets exactly its area.
    const size_t n = poly.size() / 2;
    for (int r = 0; r < height; ++r) {
      const double yc = r + 0.5;
      xs.clear();
      for (size_t i = 0; i < n; ++i) {
        const double x0 = poly[2 * i], y0 = poly[2 * i + 1];
        const double x1 = poly[2 * ((i + 1) % n)], y1 = poly[2 * ((i + 1) % n) + 1];
        if ((y0 <= yc && yc < y1) || (y1 <= yc && yc < y0))
          xs.push_back(x0 + (yc - y0) * (x1 - x0) / (y1 - y0));
      }
      std::sort(xs.begin(), xs.end());
      uint8_t* row = mask.ptr<uint8_t>(r);
      for (size_t k = 0; k + 1 < xs.size(); k += 2) {
        // Pixels whose centre c + 0.5 lies in [xs[k], xs[k+1]).
        const int c0 = std::max(0, static_cast<int>(std::ceil(xs[k] - 0.5)));
        const int c1 = std::min(width, static_cast<int>(std::ceil(xs[k + 1] - 0.5)));
        for (int c = c0; c < c1; ++c) row[c] = 1;
      }
    }
  }
  return mask;
}

}  // namespace flowclas::data
