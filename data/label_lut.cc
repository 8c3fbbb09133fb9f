#include "data/label_lut.h"

#include <stdexcept>

namespace flowclas::data {

LabelLut LabelLut::Identity(const std::vector<int>& values) {
  LabelLut lut;
  for (int v : values) lut.Map(v, v);
  return lut;
}

LabelLut LabelLut::Range(int n, const std::vector<int>& extra) {
  LabelLut lut;
  for (int v = 0; v < n; ++v) lut.Map(v, v);
  for (int v : extra) lut.Map(v, v);
  return lut;
}

LabelLut& LabelLut::Map(int from, int to) {
  if (from < 0 || from > 255 || to < 0 || to > 255)
    throw std::invalid_argument("LabelLut::Map: values must be in 0..255 (got " +
                                std::to_string(from) + " -> " + std::to_string(to) + ")");
  valid_[from] = true;
  table_[from] = static_cast<uint8_t>(to);
  return *this;
}

std::string LabelLut::AllowedList() const {
  std::string s;
  for (int v = 0; v < 256; ++v)
    if (valid_[v]) s += (s.empty() ? "" : ", ") + std::to_string(v);
  return s.empty() ? "none" : s;
}

void LabelLut::Apply(cv::Mat* labels, const std::string& file) const {
  if (labels->type() != CV_8UC1) throw std::runtime_error(file + ": label map is not CV_8UC1");
  for (int r = 0; r < labels->rows; ++r) {
    uint8_t* p = labels->ptr<uint8_t>(r);
    for (int c = 0; c < labels->cols; ++c) {
      if (!valid_[p[c]])
        throw std::runtime_error(file + ": unknown label value " + std::to_string(p[c]) +
                                 " at (x=" + std::to_string(c) + ", y=" + std::to_string(r) +
                                 ") (allowed: " + AllowedList() + ")");
      p[c] = table_[p[c]];
    }
  }
}

}  // namespace flowclas::data
