#ifndef FLOWCLAS_GRAPH_ARCHIVE_H_
#define FLOWCLAS_GRAPH_ARCHIVE_H_

// Archive: the one binary format for everything the project saves — model parameters and state,
// optimizer moments, checkpoints (model + optimizer + step + RNG) and thresholds.
//
// An archive is an ordered map from names ("flow.3.coupling.subnet.conv1.weight") to entries,
// each a float/double tensor, an int64 list, or a string. On disk:
//
//   "FLOWCLAS"  u32 format version  u32 entry count
//   per entry:  u32 name length, name bytes, u8 kind, payload
//               (tensor: u8 rank, i64 dims[rank], elements;  ints: u64 n, i64[n];  string: u64 n, bytes)
//   u32 CRC-32 of every byte before it
//
// Little-endian, as the machines we run on. Save() writes to "<path>.tmp" and renames it over
// <path>, so a crash never leaves a half-written file where a good one was. Load() checks the
// magic, the version and the checksum and names the file in every error (truncated, corrupt,
// wrong version, missing entry, wrong shape).
//
//   Archive a;
//   a.PutTensor("mu", mu.value());
//   a.PutInts("step", {1200});
//   a.Save("run/checkpoint.bin");
//   Archive b = Archive::Load("run/checkpoint.bin");
//   Tensor<float> mu = b.GetTensor<float>("mu", Shape{1, 768, 1, 1});

#include <cstdint>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include "graph/tensor.h"

namespace flowclas {

// Thrown for any unreadable, corrupt or mismatching archive; the message names the file.
class ArchiveError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class Archive {
 public:
  static constexpr uint32_t kVersion = 1;

  template <typename T>
  void PutTensor(const std::string& name, const Tensor<T>& t);
  void PutInts(const std::string& name, std::vector<int64_t> values);
  void PutString(const std::string& name, std::string value);

  bool Has(const std::string& name) const { return entries_.count(name) > 0; }
  // A tensor stored as float or double, converted to T. When `expected` is given, a different
  // stored shape is an error naming the entry and both shapes.
  template <typename T>
  Tensor<T> GetTensor(const std::string& name, const Shape* expected = nullptr) const;
  template <typename T>
  Tensor<T> GetTensor(const std::string& name, const Shape& expected) const {
    return GetTensor<T>(name, &expected);
  }
  const std::vector<int64_t>& GetInts(const std::string& name) const;
  const std::string& GetString(const std::string& name) const;
  std::vector<std::string> Names() const;

  // Entries under "<prefix>." (prefix stripped), and the inverse: merges another archive's entries
  // under a prefix. Checkpoints nest the model and optimizer archives this way.
  Archive Sub(const std::string& prefix) const;
  void Merge(const std::string& prefix, const Archive& other);

  void Save(const std::string& path) const;
  static Archive Load(const std::string& path);
  // The file name used in error messages ("<memory>" for archives never loaded).
  const std::string& source() const { return source_; }

 private:
  enum class Kind : uint8_t { kFloat = 1, kDouble = 2, kInts = 3, kString = 4 };
  struct Entry {
    Kind kind;
    Shape shape;
    std::vector<float> f;
    std::vector<double> d;
    std::vector<int64_t> ints;
    std::string str;
  };
  const Entry& Find(const std::string& name, const char* wanted) const;
  [[noreturn]] void Fail(const std::string& what) const;

  std::map<std::string, Entry> entries_;
  std::string source_ = "<memory>";
};

// CRC-32 (IEEE 802.3, as zlib computes it) of a byte range, continuing from `crc`.
uint32_t Crc32(const void* data, size_t n, uint32_t crc = 0);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_ARCHIVE_H_
