// Fuzz target: NumPy .npy score maps (eval/npy_io.h ParseNpy).

#include "eval/npy_io.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const cv::Mat m = flowclas::eval::ParseNpy(flowclas::fuzz::Text(data, size), "fuzz.npy");
    if (m.type() != CV_32FC1 || m.empty()) __builtin_trap();
  });
  return 0;
}
