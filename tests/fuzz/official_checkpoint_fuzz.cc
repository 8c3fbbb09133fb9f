// Fuzz target: the released FlowCLAS checkpoints' loader (model_io/official_checkpoint.h) on top of
// the .pth reader: the architecture read from the shapes, the strict key map, the Actnorm,
// permutation and log-normalizer checks, then the model built and loaded. The input is the whole
// Lightning file. Every shape is checked against the file before the model is built, so a small
// file cannot make the loader allocate a large model.

#include "model_io/official_checkpoint.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const flowclas::fuzz::InputFile file("official_checkpoint", reinterpret_cast<const char*>(data),
                                       size);
  flowclas::fuzz::ExpectOnlyRuntimeErrors(
      [&] { (void)flowclas::model_io::ModelFromOfficialCheckpoint(file.path()); });
  return 0;
}
