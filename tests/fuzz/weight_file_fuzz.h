#ifndef FLOWCLAS_TESTS_FUZZ_WEIGHT_FILE_FUZZ_H_
#define FLOWCLAS_TESTS_FUZZ_WEIGHT_FILE_FUZZ_H_

// The body the .pth and safetensors targets share: open the file through graph/tensor_file.h
// (format chosen by content), describe every tensor and convert every one of rank <= 4 to float
// and double, the way a model load does. TensorFileError is the reader's one error type.

#include <string>

#include "graph/tensor_file.h"
#include "tests/fuzz/fuzz_common.h"

namespace flowclas::fuzz {

inline void FuzzWeightFile(const char* target, const std::string& bytes,
                           const TensorFileOptions& options) {
  const InputFile file(target, bytes.data(), bytes.size());
  ExpectOnlyRuntimeErrors([&] {
    const TensorFile f = TensorFile::Open(file.path(), options);
    for (const std::string& name : f.Names()) {
      const TensorInfo& info = f.Info(name);
      (void)info.ShapeString();
      if (info.shape.size() > 4) continue;
      ExpectOnlyRuntimeErrors([&] { (void)f.Get<float>(name); });
      ExpectOnlyRuntimeErrors([&] { (void)f.Get<double>(name); });
    }
  });
}

}  // namespace flowclas::fuzz

#endif  // FLOWCLAS_TESTS_FUZZ_WEIGHT_FILE_FUZZ_H_
