#ifndef FLOWCLAS_TESTS_GRAPH_STORED_ZIP_H_
#define FLOWCLAS_TESTS_GRAPH_STORED_ZIP_H_

// StoredZip: a zip archive of stored (uncompressed) entries, laid out as torch.save writes them,
// for tests and fuzz targets that craft `.pth` files around a pickle of their own:
//
//   std::string pth = StoredZip({{"archive/data.pkl", pickle}, {"archive/data/0", storage}});
//
// Each entry gets its real CRC-32, so graph/tensor_file.h's reader gets past the checksum and
// into the pickle.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "graph/archive.h"  // Crc32

namespace flowclas::testing {

inline std::string StoredZip(const std::vector<std::pair<std::string, std::string>>& entries) {
  std::string out, cd;
  auto put16 = [](std::string* s, uint16_t v) { s->append(reinterpret_cast<char*>(&v), 2); };
  auto put32 = [](std::string* s, uint32_t v) { s->append(reinterpret_cast<char*>(&v), 4); };
  for (const auto& [name, data] : entries) {
    const uint32_t offset = out.size(), crc = Crc32(data.data(), data.size());
    put32(&out, 0x04034b50u);  // local file header
    for (uint16_t v : {20, 0, 0, 0, 0}) put16(&out, v);
    put32(&out, crc);
    put32(&out, data.size());
    put32(&out, data.size());
    put16(&out, name.size());
    put16(&out, 0);
    out += name + data;
    put32(&cd, 0x02014b50u);  // central directory entry
    for (uint16_t v : {20, 20, 0, 0, 0, 0}) put16(&cd, v);
    put32(&cd, crc);
    put32(&cd, data.size());
    put32(&cd, data.size());
    put16(&cd, name.size());
    for (uint16_t v : {0, 0, 0, 0}) put16(&cd, v);
    put32(&cd, 0);
    put32(&cd, offset);
    cd += name;
  }
  const uint32_t cd_offset = out.size();
  out += cd;
  put32(&out, 0x06054b50u);  // end of central directory
  for (uint16_t v : {0, 0}) put16(&out, v);
  put16(&out, entries.size());
  put16(&out, entries.size());
  put32(&out, cd.size());
  put32(&out, cd_offset);
  put16(&out, 0);
  return out;
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_GRAPH_STORED_ZIP_H_
