// Fuzz target: label maps (data/image_io.h DecodeLabel): format sniffing, the
// truncation checks, the declared-size limit, OpenCV's decoders, then
// the gray-saved-as-RGB check.

#include <opencv2/core.hpp>

#include "data/image_io.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  // 4 MP keeps one execution fast; the limit check itself is what is exercised.
  static const bool init = [] {
    flowclas::data::SetMaxImagePixels(4'000'000);
    cv::setNumThreads(0);
    return true;
  }();
  (void)init;
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const cv::Mat m = flowclas::data::DecodeLabel(flowclas::fuzz::Bytes(data, size), "fuzz");
    if (m.type() != CV_8UC1 || m.empty()) __builtin_trap();
  });
  return 0;
}
