// Fuzz target: the checkpoint archive's reading side (graph/archive.h Archive::Load), then every
// entry read back through its typed getter. Archive::Load reads a file, so each input goes through
// one per-process file (fuzz::InputFile). The CRC would stop almost every mutation at the
// checksum, so the target rewrites the last four bytes with the right CRC-32 when the input starts
// with a byte whose low bit is set: the parser behind the checksum gets fuzzed too.

#include <cstring>
#include <string>
#include <vector>

#include "graph/archive.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1) return 0;
  std::vector<char> bytes(data + 1, data + size);
  if ((data[0] & 1) && bytes.size() >= 4) {
    const uint32_t crc = flowclas::Crc32(bytes.data(), bytes.size() - 4);
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  }
  const flowclas::fuzz::InputFile file("archive", bytes.data(), bytes.size());
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const flowclas::Archive a = flowclas::Archive::Load(file.path());
    for (const std::string& name : a.Names()) {
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetTensor<float>(name); });
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetTensor<double>(name); });
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetInts(name); });
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetString(name); });
    }
  });
  return 0;
}
