// Fuzz target: encoder descriptions (encoders/encoder_description.h ParseEncoderDescription), the
// JSON that says how to run an ONNX backbone.

#include "encoders/encoder_description.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const flowclas::encoders::EncoderDescription d =
        flowclas::encoders::ParseEncoderDescription(flowclas::fuzz::Text(data, size), "fuzz.json");
    if (d.taps.count(d.default_tap) != 1) __builtin_trap();
  });
  return 0;
}
