#include "graph/archive.h"

#include <array>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string_view>

#include "graph/atomic_file.h"

namespace flowclas {

namespace {

constexpr char kMagic[8] = {'F', 'L', 'O', 'W', 'C', 'L', 'A', 'S'};

std::array<uint32_t, 256> MakeCrcTable() {
  std::array<uint32_t, 256> table{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    table[i] = c;
  }
  return table;
}

// Appends raw bytes to the buffer being built for Save().
class Writer {
 public:
  template <typename V>
  void Put(const V& v) {
    Bytes(&v, sizeof(V));
  }
  void Bytes(const void* p, size_t n) {
    const char* c = static_cast<const char*>(p);
    buf_.insert(buf_.end(), c, c + n);
  }
  std::vector<char>& buffer() { return buf_; }

 private:
  std::vector<char> buf_;
};

// Reads raw bytes of a loaded file, failing with the file name on a short read.
class Reader {
 public:
  Reader(const std::vector<char>& buf, size_t end, const std::string& path)
      : buf_(buf), end_(end), path_(path) {}
  template <typename V>
  V Get() {
    V v;
    Bytes(&v, sizeof(V));
    return v;
  }
  void Bytes(void* p, size_t n) {
    if (n > end_ - pos_)
      throw ArchiveError(path_ + ": truncated archive (needs " + std::to_string(n) +
                         " more bytes at offset " + std::to_string(pos_) + ")");
    if (n == 0) return;  // an empty entry's data() may be null: memcpy must not see it
    std::memcpy(p, buf_.data() + pos_, n);
    pos_ += n;
  }
  size_t remaining() const { return end_ - pos_; }

 private:
  const std::vector<char>& buf_;
  size_t end_;
  size_t pos_ = 0;
  const std::string& path_;
};

}  // namespace

uint32_t Crc32(const void* data, size_t n, uint32_t crc) {
  static const std::array<uint32_t, 256> table = MakeCrcTable();
  const auto* p = static_cast<const unsigned char*>(data);
  crc = ~crc;
  for (size_t i = 0; i < n; ++i) crc = table[(crc ^ p[i]) & 0xFFu] ^ (crc >> 8);
  return ~crc;
}

template <typename T>
void Archive::PutTensor(const std::string& name, const Tensor<T>& t) {
  Entry e;
  e.shape = t.shape();
  if constexpr (std::is_same_v<T, float>) {
    e.kind = Kind::kFloat;
    e.f.assign(t.data(), t.data() + t.numel());
  } else {
    e.kind = Kind::kDouble;
    e.d.assign(t.data(), t.data() + t.numel());
  }
  entries_[name] = std::move(e);
}

void Archive::PutInts(const std::string& name, std::vector<int64_t> values) {
  Entry e;
  e.kind = Kind::kInts;
  e.ints = std::move(values);
  entries_[name] = std::move(e);
}

void Archive::PutString(const std::string& name, std::string value) {
  Entry e;
  e.kind = Kind::kString;
  e.str = std::move(value);
  entries_[name] = std::move(e);
}

void Archive::Fail(const std::string& what) const { throw ArchiveError(source_ + ": " + what); }

const Archive::Entry& Archive::Find(const std::string& name, const char* wanted) const {
  auto it = entries_.find(name);
  if (it == entries_.end()) Fail("missing entry '" + name + "'");
  const Kind k = it->second.kind;
  const bool tensor = k == Kind::kFloat || k == Kind::kDouble;
  const bool ok = (std::strcmp(wanted, "tensor") == 0 && tensor) ||
                  (std::strcmp(wanted, "ints") == 0 && k == Kind::kInts) ||
                  (std::strcmp(wanted, "string") == 0 && k == Kind::kString);
  if (!ok) Fail("entry '" + name + "' is not a " + wanted);
  return it->second;
}

template <typename T>
Tensor<T> Archive::GetTensor(const std::string& name, const Shape* expected) const {
  const Entry& e = Find(name, "tensor");
  if (expected && *expected != e.shape)
    Fail("entry '" + name + "' has shape " + e.shape.ToString() + ", expected " +
         expected->ToString());
  Tensor<T> t(e.shape);
  for (int64_t i = 0; i < t.numel(); ++i)
    t[i] = e.kind == Kind::kFloat ? static_cast<T>(e.f[i]) : static_cast<T>(e.d[i]);
  return t;
}

const std::vector<int64_t>& Archive::GetInts(const std::string& name) const {
  return Find(name, "ints").ints;
}

const std::string& Archive::GetString(const std::string& name) const {
  return Find(name, "string").str;
}

std::vector<std::string> Archive::Names() const {
  std::vector<std::string> names;
  for (const auto& [name, e] : entries_) names.push_back(name);
  return names;
}

Archive Archive::Sub(const std::string& prefix) const {
  Archive out;
  out.source_ = source_;
  const std::string p = prefix + ".";
  for (const auto& [name, e] : entries_)
    if (name.compare(0, p.size(), p) == 0) out.entries_[name.substr(p.size())] = e;
  return out;
}

void Archive::Merge(const std::string& prefix, const Archive& other) {
  for (const auto& [name, e] : other.entries_) entries_[prefix + "." + name] = e;
}

void Archive::Save(const std::string& path) const {
  Writer w;
  w.Bytes(kMagic, sizeof(kMagic));
  w.Put<uint32_t>(kVersion);
  w.Put<uint32_t>(static_cast<uint32_t>(entries_.size()));
  for (const auto& [name, e] : entries_) {
    w.Put<uint32_t>(static_cast<uint32_t>(name.size()));
    w.Bytes(name.data(), name.size());
    w.Put<uint8_t>(static_cast<uint8_t>(e.kind));
    switch (e.kind) {
      case Kind::kFloat:
      case Kind::kDouble:
        w.Put<uint8_t>(static_cast<uint8_t>(e.shape.rank()));
        for (int i = 0; i < e.shape.rank(); ++i) w.Put<int64_t>(e.shape[i]);
        if (e.kind == Kind::kFloat)
          w.Bytes(e.f.data(), e.f.size() * sizeof(float));
        else
          w.Bytes(e.d.data(), e.d.size() * sizeof(double));
        break;
      case Kind::kInts:
        w.Put<uint64_t>(e.ints.size());
        w.Bytes(e.ints.data(), e.ints.size() * sizeof(int64_t));
        break;
      case Kind::kString:
        w.Put<uint64_t>(e.str.size());
        w.Bytes(e.str.data(), e.str.size());
        break;
    }
  }
  const uint32_t crc = Crc32(w.buffer().data(), w.buffer().size());
  w.Put<uint32_t>(crc);

  try {
    WriteFileAtomically(path, std::string_view(w.buffer().data(), w.buffer().size()));
  } catch (const std::runtime_error& e) {
    throw ArchiveError(e.what());
  }
}

Archive Archive::Load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ArchiveError(path + ": cannot open (missing or unreadable)");
  std::vector<char> buf((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  if (buf.size() < sizeof(kMagic) + 12 || std::memcmp(buf.data(), kMagic, sizeof(kMagic)) != 0)
    throw ArchiveError(path + ": not a FlowCLAS archive (bad magic or too short)");
  uint32_t stored_crc;
  std::memcpy(&stored_crc, buf.data() + buf.size() - 4, 4);
  Reader r(buf, buf.size() - 4, path);
  char magic[sizeof(kMagic)];
  r.Bytes(magic, sizeof(magic));
  const uint32_t version = r.Get<uint32_t>();
  if (version != kVersion)
    throw ArchiveError(path + ": archive format version " + std::to_string(version) +
                       ", this build reads version " + std::to_string(kVersion));
  if (Crc32(buf.data(), buf.size() - 4) != stored_crc)
    throw ArchiveError(path + ": checksum mismatch (the file is truncated or corrupt)");
  Archive a;
  a.source_ = path;
  const uint32_t n = r.Get<uint32_t>();
  for (uint32_t k = 0; k < n; ++k) {
    const uint32_t len = r.Get<uint32_t>();
    if (len > r.remaining()) throw ArchiveError(path + ": corrupt entry name length");
    std::string name(len, '\0');
    r.Bytes(name.data(), len);
    Entry e;
    e.kind = static_cast<Kind>(r.Get<uint8_t>());
    switch (e.kind) {
      case Kind::kFloat:
      case Kind::kDouble: {
        const int rank = r.Get<uint8_t>();
        if (rank > Shape::kMaxRank) throw ArchiveError(path + ": corrupt rank in '" + name + "'");
        std::vector<int64_t> dims(rank);
        for (int i = 0; i < rank; ++i) dims[i] = r.Get<int64_t>();
        // Checked before Shape sees them: a negative dimension, or a product past what the rest
        // of the file can hold (which also keeps numel() from overflowing), is a corrupt file.
        const size_t elem = e.kind == Kind::kFloat ? sizeof(float) : sizeof(double);
        // The product of the nonzero dimensions is bounded too: Shape::numel() multiplies them in
        // order, so {1, 2^42, 2^33, 0} overflowed before reaching the zero (a second fuzz finding).
        uint64_t nonzero = 1;
        bool zero = false;
        for (int64_t d : dims) {
          if (d < 0 || (d > 0 && static_cast<uint64_t>(d) > (uint64_t{1} << 62) / nonzero))
            throw ArchiveError(path + ": corrupt shape in '" + name + "'");
          if (d == 0) zero = true;
          else nonzero *= static_cast<uint64_t>(d);
        }
        const uint64_t count = zero ? 0 : nonzero;
        if (count > r.remaining() / elem)
          throw ArchiveError(path + ": truncated data or corrupt shape in '" + name + "'");
        e.shape = Shape(dims.begin(), dims.end());
        if (e.kind == Kind::kFloat) {
          e.f.resize(count);
          r.Bytes(e.f.data(), count * elem);
        } else {
          e.d.resize(count);
          r.Bytes(e.d.data(), count * elem);
        }
        break;
      }
      case Kind::kInts: {
        const uint64_t count = r.Get<uint64_t>();
        if (count > r.remaining() / sizeof(int64_t))
          throw ArchiveError(path + ": truncated data in '" + name + "'");
        e.ints.resize(count);
        r.Bytes(e.ints.data(), count * sizeof(int64_t));
        break;
      }
      case Kind::kString: {
        const uint64_t count = r.Get<uint64_t>();
        if (count > r.remaining()) throw ArchiveError(path + ": truncated data in '" + name + "'");
        e.str.resize(count);
        r.Bytes(e.str.data(), count);
        break;
      }
      default:
        throw ArchiveError(path + ": unknown entry kind in '" + name + "'");
    }
    a.entries_[name] = std::move(e);
  }
  if (r.remaining() != 0) throw ArchiveError(path + ": trailing bytes after the last entry");
  return a;
}

template void Archive::PutTensor(const std::string&, const Tensor<float>&);
template void Archive::PutTensor(const std::string&, const Tensor<double>&);
template Tensor<float> Archive::GetTensor(const std::string&, const Shape*) const;
template Tensor<double> Archive::GetTensor(const std::string&, const Shape*) const;

}  // namespace flowclas
