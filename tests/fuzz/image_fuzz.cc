// Fuzz target: image decoding by content (data/image_io.h DecodeImage): format sniffing, the
// truncation checks, the declared-size limit, then OpenCV's PNG / JPEG / WebP / BMP decoders.

#include "tests/fuzz/decoder_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  return flowclas::fuzz::FuzzDecoder(data, size, flowclas::data::DecodeImage, CV_8UC3);
}
