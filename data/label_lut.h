#ifndef FLOWCLAS_DATA_LABEL_LUT_H_
#define FLOWCLAS_DATA_LABEL_LUT_H_

// LabelLut: a 256-entry table that maps the label values a dataset stores to the values the
// project trains and evaluates with, and that knows which stored values are legal at all.
//
//   LabelLut lut = LabelLut::Identity({0, 1, 255});   // Fishyscapes: 0, 1, 255 as they are
//   lut.Map(2, 1);                                      // Road Anomaly: 2 means anomaly
//   lut.Apply(&labels, "ra/frames/x.labels/labels_semantic.png");
//   // a value with no entry throws "<file>: unknown label value 7 (allowed: 0, 1, 2, 255)"
//
// Conventions: semantic training labels are Cityscapes trainIds 0..18 (or a dataset's own class
// ids) with 255 = void; anomaly labels are 0 inlier, 1 anomaly, 255 void; 254 marks pasted
// outlier pixels in mixed training images (kOutlierLabel).

#include <array>
#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace flowclas::data {

constexpr uint8_t kVoidLabel = 255;     // ignored everywhere
constexpr uint8_t kOutlierLabel = 254;  // pasted Outlier Exposure pixels
constexpr uint8_t kInlierLabel = 0;     // anomaly benchmarks: normal pixel
constexpr uint8_t kAnomalyLabel = 1;    // anomaly benchmarks: anomalous pixel

class LabelLut {
 public:
  LabelLut() { valid_.fill(false); table_.fill(0); }
  // Every listed value maps to itself; all others are unknown.
  static LabelLut Identity(const std::vector<int>& values);
  // Values 0..n-1 map to themselves; `extra` values (e.g. 255) too.
  static LabelLut Range(int n, const std::vector<int>& extra = {});

  // Declares stored value `from` legal and maps it to `to`.
  LabelLut& Map(int from, int to);
  bool Known(int v) const { return v >= 0 && v < 256 && valid_[v]; }
  uint8_t operator()(int v) const { return table_[v]; }
  std::string AllowedList() const;  // "0, 1, 2, 255"

  // Maps every pixel of a CV_8UC1 map in place; throws naming `file` and the first unknown value.
  void Apply(cv::Mat* labels, const std::string& file) const;

 private:
  std::array<bool, 256> valid_;
  std::array<uint8_t, 256> table_;
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_LABEL_LUT_H_
