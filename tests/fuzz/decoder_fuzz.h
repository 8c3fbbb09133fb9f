#ifndef FLOWCLAS_TESTS_FUZZ_DECODER_FUZZ_H_
#define FLOWCLAS_TESTS_FUZZ_DECODER_FUZZ_H_

// The body the image and label targets share: decode the bytes by content with a 4 MP limit
// (keeps one execution fast; the limit check itself is what is exercised) and trap unless a
// successful decode gives a non-empty matrix of the promised type.

#include <opencv2/core.hpp>

#include "data/image_io.h"
#include "tests/fuzz/fuzz_common.h"

namespace flowclas::fuzz {

template <typename Decode>
int FuzzDecoder(const uint8_t* data, size_t size, Decode decode, int expected_type) {
  static const bool init = [] {
    data::SetMaxImagePixels(4'000'000);
    cv::setNumThreads(0);
    return true;
  }();
  (void)init;
  ExpectOnlyRuntimeErrors([&] {
    const cv::Mat m = decode(Bytes(data, size), "fuzz");
    if (m.type() != expected_type || m.empty()) __builtin_trap();
  });
  return 0;
}

}  // namespace flowclas::fuzz

#endif  // FLOWCLAS_TESTS_FUZZ_DECODER_FUZZ_H_
