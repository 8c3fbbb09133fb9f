// Fuzz target: the checkpoint archive's reading side (graph/archive.h Archive::Load), then every
// entry read back through its typed getter. Archive::Load reads a file, so each input goes through
// one per-process file under $TMPDIR (tmpfs in practice). The CRC would stop almost every mutation
// at the checksum, so the target rewrites the last four bytes with the right CRC-32 when the input
// starts with a byte whose low bit is set: the parser behind the checksum gets fuzzed too.

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

#include "graph/archive.h"
#include "tests/fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const std::string path = [] {
    const char* tmp = std::getenv("TMPDIR");
    return std::string(tmp && *tmp ? tmp : "/tmp") + "/flowclas_fuzz_archive_" +
           std::to_string(getpid()) + ".bin";
  }();
  if (size < 1) return 0;
  std::vector<char> bytes(data + 1, data + size);
  if ((data[0] & 1) && bytes.size() >= 4) {
    const uint32_t crc = flowclas::Crc32(bytes.data(), bytes.size() - 4);
    std::memcpy(bytes.data() + bytes.size() - 4, &crc, 4);
  }
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  }
  flowclas::fuzz::ExpectOnlyRuntimeErrors([&] {
    const flowclas::Archive a = flowclas::Archive::Load(path);
    for (const std::string& name : a.Names()) {
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetTensor<float>(name); });
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetTensor<double>(name); });
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetInts(name); });
      flowclas::fuzz::ExpectOnlyRuntimeErrors([&] { (void)a.GetString(name); });
    }
  });
  std::remove(path.c_str());
  return 0;
}
