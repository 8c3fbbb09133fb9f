// Fuzz target: PyTorch `.pth` / Lightning `.ckpt` files (graph/tensor_file.h): the zip reader and
// the restricted pickle machine. The first byte chooses:
//   bit 0  set: the rest is a pickle, which the target wraps in a stored zip as torch.save lays it
//          out (`x/data.pkl` with its right CRC, plus storages `x/data/0` and `x/data/1`), so that
//          mutations reach the pickle machine instead of stopping at the checksum;
//          clear: the rest is the whole file, zip structure included.
//   bit 1  read the tensors under the top-level key "state_dict" (a Lightning / mmseg checkpoint).
//   bit 2  opaque_globals: unknown globals become inert placeholders instead of an error.

#include <string>

#include "tests/fuzz/weight_file_fuzz.h"
#include "tests/graph/stored_zip.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  std::string bytes(reinterpret_cast<const char*>(data) + 1, size - 1);
  if (data[0] & 1) {
    bytes = flowclas::testing::StoredZip({{"x/data.pkl", bytes},
                                          {"x/data/0", std::string(64, '\x01')},
                                          {"x/data/1", std::string(24, '\x3f')}});
  }
  flowclas::TensorFileOptions options;
  if (data[0] & 2) options.root = "state_dict";
  options.opaque_globals = (data[0] & 4) != 0;
  flowclas::fuzz::FuzzWeightFile("pth", bytes, options);
  return 0;
}
