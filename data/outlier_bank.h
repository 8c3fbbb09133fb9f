#ifndef FLOWCLAS_DATA_OUTLIER_BANK_H_
#define FLOWCLAS_DATA_OUTLIER_BANK_H_

// OutlierBank: the source of Outlier Exposure objects — (image, object mask) pairs whose objects
// the copy-paste mixer pastes into anomaly-free training scenes.
//
//   std::unique_ptr<OutlierBank> bank = OpenOutlierBank("coco:/data/coco");  // dataset_spec.h
//   OutlierSample o = bank->Get(7);
//   // o.image CV_8UC3 RGB; o.mask CV_8UC1: 254 object, 0 background, 255 ignored
//
// The mask uses the training-label codes directly: kOutlierLabel (254) on every object pixel,
// 0 on background, 255 on pixels that must not count as either (COCO crowd regions and tiny
// instances, or the whole background in the ALLO setting). Get() is const and thread-safe.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>

namespace flowclas::data {

struct OutlierSample {
  cv::Mat image;  // CV_8UC3, RGB
  cv::Mat mask;   // CV_8UC1: 254 object, 0 background, 255 ignored
  std::string name;
};

class OutlierBank {
 public:
  virtual ~OutlierBank() = default;
  virtual int64_t size() const = 0;
  virtual OutlierSample Get(int64_t index) const = 0;
  virtual std::string Describe() const = 0;
};

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_OUTLIER_BANK_H_
