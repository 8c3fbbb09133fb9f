// Fuzz target: safetensors files (graph/tensor_file.h): the u64 header length, the JSON header
// (dtypes, shapes, data offsets: overlapping, out of range, misaligned) and the conversions of
// F32 / F16 / BF16 / F64 / integer data. The input is the whole file.

#include <string>

#include "tests/fuzz/weight_file_fuzz.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  flowclas::fuzz::FuzzWeightFile("safetensors", std::string(reinterpret_cast<const char*>(data), size),
                                 {});
  return 0;
}
