#include "data/label_colors.h"

#include <algorithm>
#include <opencv2/imgproc.hpp>
#include <stdexcept>

#include "data/label_lut.h"
#include "data/rng.h"

namespace flowclas::data {

cv::Vec3b SemanticColor(int label) {
  static const cv::Vec3b kCityscapes[19] = {
      {128, 64, 128}, {244, 35, 232}, {70, 70, 70},   {102, 102, 156}, {190, 153, 153},
      {153, 153, 153}, {250, 170, 30}, {220, 220, 0}, {107, 142, 35},  {152, 251, 152},
      {70, 130, 180},  {220, 20, 60},  {255, 0, 0},   {0, 0, 142},     {0, 0, 70},
      {0, 60, 100},    {0, 80, 100},   {0, 0, 230},   {119, 11, 32}};
  if (label == kOutlierLabel) return {0, 255, 255};
  if (label == kVoidLabel) return {0, 0, 0};
  if (label >= 0 && label < 19) return kCityscapes[label];
  const uint64_t h = SplitMix64(static_cast<uint64_t>(label));
  return {static_cast<uint8_t>(h), static_cast<uint8_t>(h >> 8), static_cast<uint8_t>(h >> 16)};
}

cv::Vec3b AnomalyColor(int label) {
  if (label == kInlierLabel) return {110, 110, 110};
  if (label == kAnomalyLabel) return {255, 140, 0};
  if (label == kOutlierLabel) return {0, 255, 255};
  if (label == kVoidLabel) return {0, 0, 0};
  return SemanticColor(label);
}

namespace {
cv::Mat Colorize(const cv::Mat& labels, cv::Vec3b (*color)(int)) {
  if (labels.type() != CV_8UC1) throw std::invalid_argument("Colorize: labels must be CV_8UC1");
  cv::Vec3b lut[256];
  for (int v = 0; v < 256; ++v) lut[v] = color(v);
  cv::Mat out(labels.size(), CV_8UC3);
  for (int r = 0; r < labels.rows; ++r) {
    const uint8_t* src = labels.ptr<uint8_t>(r);
    cv::Vec3b* dst = out.ptr<cv::Vec3b>(r);
    for (int c = 0; c < labels.cols; ++c) dst[c] = lut[src[c]];
  }
  return out;
}
}  // namespace

cv::Mat ColorizeSemantic(const cv::Mat& labels) { return Colorize(labels, SemanticColor); }
cv::Mat ColorizeAnomaly(const cv::Mat& labels) { return Colorize(labels, AnomalyColor); }

cv::Mat MakeContactSheet(const std::vector<std::vector<cv::Mat>>& rows, int tile_width) {
  constexpr int kGutter = 4;
  if (rows.empty() || tile_width <= 0) throw std::invalid_argument("MakeContactSheet: no tiles");
  size_t cols = 0;
  std::vector<int> row_h;
  for (const auto& row : rows) {
    cols = std::max(cols, row.size());
    int h = 0;
    for (const cv::Mat& m : row)
      h = std::max(h, static_cast<int>(std::lround(double(m.rows) * tile_width / m.cols)));
    row_h.push_back(h);
  }
  int total_h = kGutter;
  for (int h : row_h) total_h += h + kGutter;
  cv::Mat sheet(total_h, kGutter + static_cast<int>(cols) * (tile_width + kGutter), CV_8UC3,
                cv::Scalar::all(255));
  int y = kGutter;
  for (size_t r = 0; r < rows.size(); ++r) {
    int x = kGutter;
    for (const cv::Mat& m : rows[r]) {
      cv::Mat rgb = m;
      if (m.type() == CV_8UC1) cv::cvtColor(m, rgb, cv::COLOR_GRAY2RGB);
      if (rgb.type() != CV_8UC3) throw std::invalid_argument("MakeContactSheet: tiles must be 8-bit");
      const int h = static_cast<int>(std::lround(double(m.rows) * tile_width / m.cols));
      cv::Mat tile;
      cv::resize(rgb, tile, cv::Size(tile_width, std::max(1, h)), 0, 0, cv::INTER_NEAREST);
      tile.copyTo(sheet(cv::Rect(x, y, tile.cols, tile.rows)));
      x += tile_width + kGutter;
    }
    y += row_h[r] + kGutter;
  }
  return sheet;
}

}  // namespace flowclas::data
