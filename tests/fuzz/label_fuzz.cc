// Fuzz target: label maps (data/image_io.h DecodeLabel): format sniffing, the truncation checks,
// the declared-size limit, OpenCV's decoders, then the gray-saved-as-RGB check.

#include "tests/fuzz/decoder_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return flowclas::fuzz::FuzzDecoder(data, size, flowclas::data::DecodeLabel, CV_8UC1);
}
