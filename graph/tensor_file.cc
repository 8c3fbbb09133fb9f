#include "graph/tensor_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>

#include "graph/archive.h"  // Crc32

namespace flowclas {

// ---------------------------------------------------------------------------------------------
// The mapped file.

struct TensorFile::Mapping {
  const unsigned char* data = nullptr;
  size_t size = 0;
  ~Mapping() {
    if (data != nullptr && size > 0) munmap(const_cast<unsigned char*>(data), size);
  }
};

namespace {

[[noreturn]] void Fail(const std::string& path, const std::string& what) {
  throw TensorFileError(path + ": " + what);
}

std::shared_ptr<TensorFile::Mapping> MapFile(const std::string& path) {
  const int fd = open(path.c_str(), O_RDONLY);
  if (fd < 0) Fail(path, "cannot open (" + std::string(std::strerror(errno)) + ")");
  struct stat st;
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    close(fd);
    Fail(path, "not a regular file");
  }
  auto m = std::make_shared<TensorFile::Mapping>();
  m->size = static_cast<size_t>(st.st_size);
  if (m->size > 0) {
    void* p = mmap(nullptr, m->size, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      close(fd);
      Fail(path, "cannot map (" + std::string(std::strerror(errno)) + ")");
    }
    m->data = static_cast<const unsigned char*>(p);
  }
  close(fd);
  return m;
}

template <typename V>
V LoadLE(const unsigned char* p) {
  V v;
  std::memcpy(&v, p, sizeof(V));  // the machines we run on are little-endian
  return v;
}

// a * b without overflow, or -1.
int64_t CheckedMul(int64_t a, int64_t b) {
  if (a < 0 || b < 0) return -1;
  if (a != 0 && b > std::numeric_limits<int64_t>::max() / a) return -1;
  return a * b;
}

float HalfToFloat(uint16_t h) {
  const uint32_t sign = (h & 0x8000u) << 16;
  uint32_t exp = (h >> 10) & 0x1f, mant = h & 0x3ffu, bits;
  if (exp == 0) {
    if (mant == 0) {
      bits = sign;
    } else {  // subnormal: renormalise
      exp = 127 - 15 + 1;
      while ((mant & 0x400u) == 0) {
        mant <<= 1;
        --exp;
      }
      bits = sign | (exp << 23) | ((mant & 0x3ffu) << 13);
    }
  } else if (exp == 31) {
    bits = sign | 0x7f800000u | (mant << 13);
  } else {
    bits = sign | ((exp + 127 - 15) << 23) | (mant << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

float BFloat16ToFloat(uint16_t b) {
  const uint32_t bits = static_cast<uint32_t>(b) << 16;
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

double ElementAsDouble(TensorDType t, const unsigned char* p) {
  switch (t) {
    case TensorDType::kF32:
      return LoadLE<float>(p);
    case TensorDType::kF16:
      return HalfToFloat(LoadLE<uint16_t>(p));
    case TensorDType::kBF16:
      return BFloat16ToFloat(LoadLE<uint16_t>(p));
    case TensorDType::kF64:
      return LoadLE<double>(p);
    case TensorDType::kI64:
      return static_cast<double>(LoadLE<int64_t>(p));
    case TensorDType::kI32:
      return LoadLE<int32_t>(p);
    case TensorDType::kI16:
      return LoadLE<int16_t>(p);
    case TensorDType::kI8:
      return static_cast<int8_t>(*p);
    case TensorDType::kU8:
      return *p;
    case TensorDType::kBool:
      return *p != 0 ? 1.0 : 0.0;
  }
  return 0;
}

std::string ShapeText(const std::vector<int64_t>& s) {
  std::string out = "[";
  for (size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

// The zip's local-header signature "PK\3\4", or PROTO 2-5, an optional FRAME, then LONG1 with the
// ten bytes of torch's legacy magic number 0x1950a86a20f9469cfc6c, little-endian.
TorchSaveLayout LayoutOf(const unsigned char* d, size_t n) {
  if (n >= 4 && LoadLE<uint32_t>(d) == 0x04034b50u) return TorchSaveLayout::kZip;
  static const unsigned char kMagic[] = {0x8a, 10,   0x6c, 0xfc, 0x9c, 0x46,
                                         0xf9, 0x20, 0x6a, 0xa8, 0x50, 0x19};
  if (n < 2 || d[0] != 0x80 || d[1] < 2 || d[1] > 5) return TorchSaveLayout::kNone;
  const size_t at = n > 2 && d[2] == 0x95 ? 11 : 2;
  return n >= at + sizeof(kMagic) && std::memcmp(d + at, kMagic, sizeof(kMagic)) == 0
             ? TorchSaveLayout::kLegacy
             : TorchSaveLayout::kNone;
}

std::vector<int64_t> RowMajorStrides(const std::vector<int64_t>& shape) {
  std::vector<int64_t> st(shape.size(), 1);
  for (int i = static_cast<int>(shape.size()) - 2; i >= 0; --i) st[i] = st[i + 1] * shape[i + 1];
  return st;
}

// ---------------------------------------------------------------------------------------------
// Zip (stored entries), enough for torch.save.

struct ZipEntry {
  size_t offset = 0;  // of the data in the file
  size_t size = 0;
  uint32_t crc = 0;
};

std::map<std::string, ZipEntry> ReadZip(const std::string& path, const unsigned char* d, size_t n) {
  // End of central directory: the last "PK\5\6" in the final 64 KiB + 22 bytes.
  if (n < 22) Fail(path, "truncated zip (no end-of-central-directory record)");
  size_t eocd = std::string::npos;
  const size_t lowest = n > 22 + 65535 ? n - 22 - 65535 : 0;
  for (size_t i = n - 22 + 1; i-- > lowest;) {
    if (LoadLE<uint32_t>(d + i) == 0x06054b50u) {
      eocd = i;
      break;
    }
  }
  if (eocd == std::string::npos)
    Fail(path, "truncated or corrupt zip (no end-of-central-directory)");
  uint64_t count = LoadLE<uint16_t>(d + eocd + 10);
  uint64_t cd_size = LoadLE<uint32_t>(d + eocd + 12);
  uint64_t cd_offset = LoadLE<uint32_t>(d + eocd + 16);
  if (count == 0xffff || cd_size == 0xffffffffu || cd_offset == 0xffffffffu) {
    // Zip64: a locator 20 bytes before the classic record points at the zip64 record.
    if (eocd < 20 || LoadLE<uint32_t>(d + eocd - 20) != 0x07064b50u)
      Fail(path, "corrupt zip64 (no locator)");
    const uint64_t rec = LoadLE<uint64_t>(d + eocd - 20 + 8);
    if (n < 56 || rec > n - 56 || LoadLE<uint32_t>(d + rec) != 0x06064b50u)
      Fail(path, "corrupt zip64 end-of-central-directory record");
    count = LoadLE<uint64_t>(d + rec + 32);
    cd_size = LoadLE<uint64_t>(d + rec + 40);
    cd_offset = LoadLE<uint64_t>(d + rec + 48);
  }
  if (cd_offset > n || cd_size > n - cd_offset)
    Fail(path, "truncated zip (central directory out of range)");
  std::map<std::string, ZipEntry> entries;
  size_t p = cd_offset;
  const size_t cd_end = cd_offset + cd_size;
  for (uint64_t e = 0; e < count; ++e) {
    if (p + 46 > cd_end || LoadLE<uint32_t>(d + p) != 0x02014b50u)
      Fail(path, "corrupt zip central directory (entry " + std::to_string(e) + ")");
    const uint16_t flags = LoadLE<uint16_t>(d + p + 8);
    const uint16_t method = LoadLE<uint16_t>(d + p + 10);
    const uint32_t crc = LoadLE<uint32_t>(d + p + 16);
    uint64_t csize = LoadLE<uint32_t>(d + p + 20), usize = LoadLE<uint32_t>(d + p + 24);
    const uint16_t nlen = LoadLE<uint16_t>(d + p + 28), elen = LoadLE<uint16_t>(d + p + 30),
                   clen = LoadLE<uint16_t>(d + p + 32);
    uint64_t local = LoadLE<uint32_t>(d + p + 42);
    if (p + 46 + nlen + elen + clen > cd_end) Fail(path, "corrupt zip central directory (names)");
    std::string name(reinterpret_cast<const char*>(d + p + 46), nlen);
    // Zip64 extra field (id 1): the 64-bit values of the fields that read 0xffffffff, in order.
    for (size_t x = p + 46 + nlen; x + 4 <= p + 46 + nlen + elen;) {
      const uint16_t id = LoadLE<uint16_t>(d + x), len = LoadLE<uint16_t>(d + x + 2);
      if (x + 4 + len > p + 46 + nlen + elen) Fail(path, "corrupt zip extra field in " + name);
      if (id == 1) {
        size_t q = x + 4;
        auto next = [&](uint64_t* v) {
          if (*v != 0xffffffffu) return;
          if (q + 8 > x + 4 + len) Fail(path, "corrupt zip64 extra field in " + name);
          *v = LoadLE<uint64_t>(d + q);
          q += 8;
        };
        next(&usize);
        next(&csize);
        next(&local);
      }
      x += 4 + len;
    }
    if (method != 0)
      Fail(path, "zip entry " + name + " is compressed (method " + std::to_string(method) +
                     "); only stored entries are read (torch.save writes them uncompressed)");
    if (flags & 1) Fail(path, "zip entry " + name + " is encrypted");
    if (csize != usize) Fail(path, "zip entry " + name + ": sizes disagree");
    if (local > n || n - local < 30 || LoadLE<uint32_t>(d + local) != 0x04034b50u)
      Fail(path, "truncated zip (local header of " + name + " out of range)");
    const size_t data =
        local + 30 + LoadLE<uint16_t>(d + local + 26) + LoadLE<uint16_t>(d + local + 28);
    if (data > n || usize > n - data)
      Fail(path, "truncated zip (data of " + name + " runs past the end of the file)");
    entries[name] = ZipEntry{data, static_cast<size_t>(usize), crc};
    p += 46 + nlen + elen + clen;
  }
  return entries;
}

// ---------------------------------------------------------------------------------------------
// The restricted pickle machine.

struct PyValue;
using PyRef = std::shared_ptr<PyValue>;

struct PyValue {
  enum Kind {
    kNone,
    kBool,
    kInt,
    kFloat,
    kString,
    kBytes,
    kTuple,
    kList,
    kDict,
    kGlobal,
    kStorage,
    kTensor,
    kOpaque,
    kMark
  };
  Kind kind = kNone;
  int64_t i = 0;
  double f = 0;
  std::string s;                              // string / bytes / global "module.name" / storage key
  std::vector<PyRef> items;                   // tuple, list
  std::vector<std::pair<PyRef, PyRef>> dict;  // insertion order
  TensorDType dtype = TensorDType::kF32;      // storage
  TensorInfo tensor;                          // tensor
  int64_t storage_bytes = 0;                  // storage
  const unsigned char* storage_data = nullptr;  // storage
};

PyRef Make(PyValue::Kind k) {
  auto v = std::make_shared<PyValue>();
  v->kind = k;
  return v;
}

bool StorageDType(const std::string& global, TensorDType* t) {
  static const std::map<std::string, TensorDType> kTypes = {
      {"torch.FloatStorage", TensorDType::kF32},     {"torch.HalfStorage", TensorDType::kF16},
      {"torch.BFloat16Storage", TensorDType::kBF16}, {"torch.DoubleStorage", TensorDType::kF64},
      {"torch.LongStorage", TensorDType::kI64},      {"torch.IntStorage", TensorDType::kI32},
      {"torch.ShortStorage", TensorDType::kI16},     {"torch.CharStorage", TensorDType::kI8},
      {"torch.ByteStorage", TensorDType::kU8},       {"torch.BoolStorage", TensorDType::kBool}};
  auto it = kTypes.find(global);
  if (it == kTypes.end()) return false;
  *t = it->second;
  return true;
}

bool AcceptedGlobal(const std::string& g) {
  TensorDType t;
  return g == "collections.OrderedDict" || g == "torch._utils._rebuild_tensor_v2" ||
         g == "torch._utils._rebuild_parameter" ||
         g == "torch._utils._rebuild_parameter_with_state" || StorageDType(g, &t);
}

class PickleMachine {
 public:
  PickleMachine(const std::string& path, const unsigned char* d, size_t n,
                const std::map<std::string, ZipEntry>& zip, const std::string& prefix,
                const unsigned char* file, bool opaque)
      : path_(path), d_(d), n_(n), zip_(zip), prefix_(prefix), file_(file), opaque_(opaque) {}

  PyRef Run() {
    while (true) {
      const size_t at = pos_;
      const uint8_t op = Byte();
      switch (op) {
        case 0x80:
          Byte();
          break;  // PROTO
        case 0x95:
          Bytes(8);
          break;  // FRAME (length only)
        case '}':
          Push(Make(PyValue::kDict));
          break;
        case ']':
          Push(Make(PyValue::kList));
          break;
        case ')':
          Push(Make(PyValue::kTuple));
          break;
        case 0x8f:
          Push(Make(PyValue::kList));
          break;  // EMPTY_SET: a list will do
        case '(':
          Push(Make(PyValue::kMark));
          break;
        case 'N':
          Push(Make(PyValue::kNone));
          break;
        case 0x88:
        case 0x89: {  // NEWTRUE, NEWFALSE
          auto v = Make(PyValue::kBool);
          v->i = op == 0x88;
          Push(v);
          break;
        }
        case 'J':
          PushInt(LoadLE<int32_t>(Bytes(4)));
          break;
        case 'K':
          PushInt(Byte());
          break;
        case 'M':
          PushInt(LoadLE<uint16_t>(Bytes(2)));
          break;
        case 0x8a: {  // LONG1
          const int len = Byte();
          if (len > 8) Fail(path_, "pickle: integer of " + std::to_string(len) + " bytes");
          const unsigned char* p = Bytes(len);
          uint64_t u = 0;
          for (int k = 0; k < len; ++k) u |= static_cast<uint64_t>(p[k]) << (8 * k);
          if (len > 0 && len < 8 && (p[len - 1] & 0x80)) u |= ~uint64_t{0} << (8 * len);
          PushInt(static_cast<int64_t>(u));
          break;
        }
        case 'G': {  // BINFLOAT, big-endian
          const unsigned char* p = Bytes(8);
          uint64_t u = 0;
          for (int k = 0; k < 8; ++k) u = (u << 8) | p[k];
          auto v = Make(PyValue::kFloat);
          std::memcpy(&v->f, &u, 8);
          Push(v);
          break;
        }
        case 'X':
          PushString(PyValue::kString, LoadLE<uint32_t>(Bytes(4)));
          break;
        case 0x8c:
          PushString(PyValue::kString, Byte());
          break;
        case 0x8d:
          PushString(PyValue::kString, LoadLE<uint64_t>(Bytes(8)));
          break;
        case 'T':
          PushString(PyValue::kBytes, LoadLE<uint32_t>(Bytes(4)));
          break;
        case 'U':
          PushString(PyValue::kBytes, Byte());
          break;
        case 'B':
          PushString(PyValue::kBytes, LoadLE<uint32_t>(Bytes(4)));
          break;
        case 'C':
          PushString(PyValue::kBytes, Byte());
          break;
        case 'q':
          memo_[Byte()] = Top();
          break;
        case 'r':
          memo_[LoadLE<uint32_t>(Bytes(4))] = Top();
          break;
        case 0x94: {
          const uint32_t k = static_cast<uint32_t>(memo_.size());
          memo_[k] = Top();
          break;
        }
        case 'h':
          Push(Memo(Byte()));
          break;
        case 'j':
          Push(Memo(LoadLE<uint32_t>(Bytes(4))));
          break;
        case 'c': {  // GLOBAL "module\nname\n"
          const std::string module = Line(), name = Line();
          Push(Global(module + "." + name));
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          PyRef name = Pop(), module = Pop();
          if (name->kind != PyValue::kString || module->kind != PyValue::kString)
            Fail(path_, "pickle: STACK_GLOBAL needs two strings");
          Push(Global(module->s + "." + name->s));
          break;
        }
        case 't': {
          auto t = Make(PyValue::kTuple);
          t->items = PopToMark();
          Push(t);
          break;
        }
        case 0x85:
        case 0x86:
        case 0x87: {  // TUPLE1..3
          auto t = Make(PyValue::kTuple);
          t->items.resize(op - 0x84);
          for (size_t k = t->items.size(); k-- > 0;) t->items[k] = Pop();
          Push(t);
          break;
        }
        case 'a': {
          PyRef v = Pop();
          List(Top())->items.push_back(v);
          break;
        }
        case 'e':
        case 0x90: {  // APPENDS, ADDITEMS
          std::vector<PyRef> vs = PopToMark();
          PyRef l = List(Top());
          l->items.insert(l->items.end(), vs.begin(), vs.end());
          break;
        }
        case 's': {
          PyRef v = Pop(), k = Pop();
          Dict(Top())->dict.emplace_back(k, v);
          break;
        }
        case 'u': {
          std::vector<PyRef> kv = PopToMark();
          if (kv.size() % 2) Fail(path_, "pickle: SETITEMS with an odd count");
          PyRef dct = Dict(Top());
          for (size_t k = 0; k < kv.size(); k += 2) dct->dict.emplace_back(kv[k], kv[k + 1]);
          break;
        }
        case 'Q':
          Push(PersistentLoad(Pop()));
          break;  // BINPERSID
        case 'R': {
          PyRef args = Pop(), fn = Pop();
          Push(Call(fn, args));
          break;
        }
        case 0x81: {  // NEWOBJ cls args
          PyRef args = Pop(), cls = Pop();
          Push(Call(cls, args));
          break;
        }
        case 'b': {  // BUILD: state of an object; ignored
          Pop();
          const PyRef& obj = Top();
          if (obj->kind != PyValue::kDict && obj->kind != PyValue::kTensor &&
              obj->kind != PyValue::kOpaque)
            Fail(path_, "pickle: BUILD on an unsupported object");
          break;
        }
        case '.': {
          if (stack_.size() != 1)
            Fail(path_, "pickle: STOP with a stack of " + std::to_string(stack_.size()));
          return stack_.back();
        }
        default: {
          std::ostringstream os;
          os << "pickle: opcode 0x" << std::hex << static_cast<int>(op) << std::dec << " at offset "
             << at << " is not one a state dict uses; refused";
          Fail(path_, os.str());
        }
      }
    }
  }

 private:
  uint8_t Byte() { return *Bytes(1); }
  const unsigned char* Bytes(uint64_t k) {
    if (k > n_ - pos_) Fail(path_, "pickle: truncated (data.pkl ends inside an opcode)");
    const unsigned char* p = d_ + pos_;
    pos_ += k;
    return p;
  }
  std::string Line() {
    std::string s;
    while (true) {
      const char c = static_cast<char>(Byte());
      if (c == '\n') return s;
      s += c;
      if (s.size() > 256) Fail(path_, "pickle: global name too long");
    }
  }
  void Push(PyRef v) {
    if (stack_.size() > (1u << 20)) Fail(path_, "pickle: stack too deep");
    stack_.push_back(std::move(v));
  }
  void PushInt(int64_t i) {
    auto v = Make(PyValue::kInt);
    v->i = i;
    Push(v);
  }
  void PushString(PyValue::Kind k, uint64_t len) {
    auto v = Make(k);
    const unsigned char* p = Bytes(len);
    v->s.assign(reinterpret_cast<const char*>(p), len);
    Push(v);
  }
  PyRef Pop() {
    if (stack_.empty() || stack_.back()->kind == PyValue::kMark)
      Fail(path_, "pickle: stack underflow");
    PyRef v = stack_.back();
    stack_.pop_back();
    return v;
  }
  const PyRef& Top() {
    if (stack_.empty()) Fail(path_, "pickle: stack underflow");
    return stack_.back();
  }
  std::vector<PyRef> PopToMark() {
    size_t m = stack_.size();
    while (m > 0 && stack_[m - 1]->kind != PyValue::kMark) --m;
    if (m == 0) Fail(path_, "pickle: no MARK");
    std::vector<PyRef> out(stack_.begin() + m, stack_.end());
    stack_.resize(m - 1);
    return out;
  }
  PyRef Memo(uint32_t k) {
    auto it = memo_.find(k);
    if (it == memo_.end()) Fail(path_, "pickle: memo key " + std::to_string(k) + " unset");
    return it->second;
  }
  PyRef List(const PyRef& v) {
    if (v->kind != PyValue::kList) Fail(path_, "pickle: APPEND to a non-list");
    return v;
  }
  PyRef Dict(const PyRef& v) {
    if (v->kind != PyValue::kDict) Fail(path_, "pickle: SETITEM on a non-dict");
    return v;
  }
  PyRef Global(const std::string& g) {
    if (!AcceptedGlobal(g)) {
      if (opaque_) return Make(PyValue::kOpaque);
      Fail(path_, "pickle: global " + g +
                      " is refused (only collections.OrderedDict, torch._utils._rebuild_tensor_v2,"
                      " _rebuild_parameter and torch.*Storage are accepted)");
    }
    auto v = Make(PyValue::kGlobal);
    v->s = g;
    return v;
  }
  int64_t Int(const PyRef& v, const char* what) {
    if (v->kind != PyValue::kInt && v->kind != PyValue::kBool)
      Fail(path_, std::string("pickle: ") + what + " is not an integer");
    return v->i;
  }
  std::vector<int64_t> Ints(const PyRef& v, const char* what) {
    if (v->kind != PyValue::kTuple && v->kind != PyValue::kList)
      Fail(path_, std::string("pickle: ") + what + " is not a tuple");
    std::vector<int64_t> out;
    for (const PyRef& e : v->items) out.push_back(Int(e, what));
    return out;
  }
  PyRef PersistentLoad(const PyRef& pid) {
    // ('storage', torch.<Type>Storage, key, location, numel)
    if (pid->kind != PyValue::kTuple || pid->items.size() != 5 ||
        pid->items[0]->kind != PyValue::kString || pid->items[0]->s != "storage" ||
        pid->items[1]->kind != PyValue::kGlobal || pid->items[2]->kind != PyValue::kString)
      Fail(path_, "pickle: persistent id is not a torch storage reference");
    auto st = Make(PyValue::kStorage);
    if (!StorageDType(pid->items[1]->s, &st->dtype))
      Fail(path_, "pickle: storage type " + pid->items[1]->s + " is not read");
    const int64_t numel = Int(pid->items[4], "storage size");
    auto it = zip_.find(prefix_ + "data/" + pid->items[2]->s);
    if (it == zip_.end())
      Fail(path_, "storage " + pid->items[2]->s + " has no zip entry " + prefix_ + "data/" +
                      pid->items[2]->s);
    const int64_t bytes = CheckedMul(numel, TensorDTypeSize(st->dtype));
    if (bytes < 0 || static_cast<uint64_t>(bytes) > it->second.size)
      Fail(path_, "storage " + pid->items[2]->s + " holds " + std::to_string(it->second.size) +
                      " bytes, fewer than its " + std::to_string(numel) + " elements");
    st->storage_bytes = bytes;
    st->storage_data = file_ + it->second.offset;
    st->s = pid->items[2]->s;
    return st;
  }
  PyRef Call(const PyRef& fn, const PyRef& args) {
    if (fn->kind == PyValue::kOpaque) return Make(PyValue::kOpaque);
    if (fn->kind != PyValue::kGlobal || args->kind != PyValue::kTuple)
      Fail(path_, "pickle: REDUCE of something that is not an accepted global");
    const std::string& g = fn->s;
    const auto& a = args->items;
    if (g == "collections.OrderedDict") {
      if (!a.empty()) Fail(path_, "pickle: OrderedDict with arguments");
      return Make(PyValue::kDict);
    }
    if (g == "torch._utils._rebuild_parameter" ||
        g == "torch._utils._rebuild_parameter_with_state") {
      if (a.empty() || a[0]->kind != PyValue::kTensor)
        Fail(path_, "pickle: bad _rebuild_parameter");
      return a[0];
    }
    if (g == "torch._utils._rebuild_tensor_v2") {
      if (a.size() < 4 || a[0]->kind != PyValue::kStorage)
        Fail(path_, "pickle: bad _rebuild_tensor_v2 arguments");
      const PyValue& st = *a[0];
      auto t = Make(PyValue::kTensor);
      TensorInfo& info = t->tensor;
      info.dtype = st.dtype;
      const int64_t offset = Int(a[1], "storage offset");
      info.shape = Ints(a[2], "tensor size");
      info.strides = Ints(a[3], "tensor stride");
      if (info.shape.size() != info.strides.size())
        Fail(path_, "pickle: tensor size and stride differ in length");
      // The farthest element must lie inside the storage.
      int64_t last = offset, numel = 1;
      for (size_t k = 0; k < info.shape.size(); ++k) {
        if (info.shape[k] < 0 || info.strides[k] < 0)
          Fail(path_, "pickle: negative size or stride");
        numel = CheckedMul(numel, info.shape[k]);
        const int64_t reach =
            CheckedMul(info.shape[k] > 0 ? info.shape[k] - 1 : 0, info.strides[k]);
        if (numel < 0 || reach < 0 || last > std::numeric_limits<int64_t>::max() - reach)
          Fail(path_, "pickle: tensor extent overflows");
        last += reach;
      }
      const int64_t elems = st.storage_bytes / TensorDTypeSize(st.dtype);
      if (offset < 0 || (numel > 0 && last >= elems))
        Fail(path_, "tensor of shape " + ShapeText(info.shape) + " at offset " +
                        std::to_string(offset) + " reaches past its storage " + st.s + " (" +
                        std::to_string(elems) + " elements)");
      info.data = st.storage_data + offset * TensorDTypeSize(st.dtype);
      return t;
    }
    Fail(path_, "pickle: " + g + " cannot be called");
  }

  const std::string& path_;
  const unsigned char* d_;
  size_t n_, pos_ = 0;
  const std::map<std::string, ZipEntry>& zip_;
  const std::string& prefix_;
  const unsigned char* file_;
  bool opaque_;
  std::vector<PyRef> stack_;
  std::map<uint32_t, PyRef> memo_;
};

}  // namespace

// ---------------------------------------------------------------------------------------------

class TensorFileParser {
 public:
  static void Pth(TensorFile* f, const TensorFileOptions& o) {
    const unsigned char* d = f->map_->data;
    auto zip = ReadZip(f->path_, d, f->map_->size);
    std::string pkl;
    for (const auto& [name, e] : zip) {
      if (name.size() >= 8 && name.compare(name.size() - 8, 8, "data.pkl") == 0 &&
          (pkl.empty() || name.size() < pkl.size()))
        pkl = name;
    }
    if (pkl.empty()) Fail(f->path_, "zip has no data.pkl: not a torch.save file");
    const std::string prefix = pkl.substr(0, pkl.size() - 8);
    auto bo = zip.find(prefix + "byteorder");
    if (bo != zip.end() && std::string(reinterpret_cast<const char*>(d + bo->second.offset),
                                       bo->second.size) != "little")
      Fail(f->path_, "big-endian storages are not read");
    const ZipEntry& e = zip[pkl];
    if (Crc32(d + e.offset, e.size) != e.crc) Fail(f->path_, pkl + ": CRC mismatch (corrupt file)");
    PickleMachine vm(f->path_, d + e.offset, e.size, zip, prefix, d, o.opaque_globals);
    PyRef root = vm.Run();
    if (!o.root.empty()) {
      PyRef found;
      if (root->kind == PyValue::kDict)
        for (const auto& [k, v] : root->dict)
          if (k->kind == PyValue::kString && k->s == o.root) found = v;
      if (!found) Fail(f->path_, "has no top-level entry \"" + o.root + "\"");
      root = found;
    }
    if (root->kind != PyValue::kDict) Fail(f->path_, "does not hold a dict of tensors");
    Flatten(f, *root, "", o.prefix);
  }

  static void Flatten(TensorFile* f, const PyValue& dict, const std::string& at,
                      const std::string& prefix) {
    for (const auto& [k, v] : dict.dict) {
      if (k->kind != PyValue::kString) continue;
      const std::string name = at + k->s;
      if (v->kind == PyValue::kDict) {
        Flatten(f, *v, name + ".", prefix);
      } else if (v->kind == PyValue::kTensor) {
        if (name.compare(0, prefix.size(), prefix) == 0)
          f->tensors_[name.substr(prefix.size())] = v->tensor;
      }
    }
  }

  static void Safetensors(TensorFile* f, const TensorFileOptions& o) {
    const unsigned char* d = f->map_->data;
    const size_t n = f->map_->size;
    if (n < 8) Fail(f->path_, "truncated safetensors (no header length)");
    const uint64_t hlen = LoadLE<uint64_t>(d);
    if (hlen > n - 8)
      Fail(f->path_, "safetensors header length " + std::to_string(hlen) +
                         " is larger than the file (" + std::to_string(n) + " bytes)");
    nlohmann::json h;
    try {
      h = nlohmann::json::parse(d + 8, d + 8 + hlen);
    } catch (const std::exception& ex) {
      Fail(f->path_, std::string("safetensors header is not valid JSON (") + ex.what() + ")");
    }
    if (!h.is_object()) Fail(f->path_, "safetensors header is not a JSON object");
    const size_t base = 8 + hlen, data_size = n - base;
    std::vector<std::pair<uint64_t, uint64_t>> ranges;
    std::vector<std::string> range_names;
    for (auto it = h.begin(); it != h.end(); ++it) {
      if (it.key() == "__metadata__") continue;
      const nlohmann::json& e = it.value();
      const std::string& name = it.key();
      if (!e.is_object() || !e.contains("dtype") || !e.contains("shape") ||
          !e.contains("data_offsets") || !e["dtype"].is_string() || !e["shape"].is_array() ||
          !e["data_offsets"].is_array() || e["data_offsets"].size() != 2)
        Fail(f->path_, "safetensors entry " + name + " lacks dtype, shape or data_offsets");
      static const std::map<std::string, TensorDType> kTypes = {
          {"F32", TensorDType::kF32},  {"F16", TensorDType::kF16}, {"BF16", TensorDType::kBF16},
          {"F64", TensorDType::kF64},  {"I64", TensorDType::kI64}, {"I32", TensorDType::kI32},
          {"I16", TensorDType::kI16},  {"I8", TensorDType::kI8},   {"U8", TensorDType::kU8},
          {"BOOL", TensorDType::kBool}};
      const std::string dt = e["dtype"].get<std::string>();
      auto t = kTypes.find(dt);
      if (t == kTypes.end())
        Fail(f->path_, "safetensors entry " + name + " has dtype " + dt +
                           ", which is not read (F32, F16, BF16, F64 and integers are)");
      TensorInfo info;
      info.dtype = t->second;
      int64_t numel = 1;
      for (const auto& s : e["shape"]) {
        if (!s.is_number_unsigned()) Fail(f->path_, "safetensors entry " + name + ": bad shape");
        info.shape.push_back(s.get<int64_t>());
        numel = CheckedMul(numel, info.shape.back());
        if (numel < 0) Fail(f->path_, "safetensors entry " + name + ": shape overflows");
      }
      info.strides = RowMajorStrides(info.shape);
      const auto& off = e["data_offsets"];
      if (!off[0].is_number_unsigned() || !off[1].is_number_unsigned())
        Fail(f->path_, "safetensors entry " + name + ": bad data_offsets");
      const uint64_t b = off[0].get<uint64_t>(), en = off[1].get<uint64_t>();
      if (b > en || en > data_size)
        Fail(f->path_, "safetensors entry " + name + ": data_offsets [" + std::to_string(b) + ", " +
                           std::to_string(en) + "] out of range (data is " +
                           std::to_string(data_size) + " bytes)");
      const int64_t bytes = CheckedMul(numel, TensorDTypeSize(info.dtype));
      if (bytes < 0 || static_cast<uint64_t>(bytes) != en - b)
        Fail(f->path_, "safetensors entry " + name + ": " + std::to_string(en - b) +
                           " bytes for shape " + ShapeText(info.shape) + " of " + dt);
      info.data = d + base + b;
      if (name.compare(0, o.prefix.size(), o.prefix) == 0)
        f->tensors_[name.substr(o.prefix.size())] = info;
      ranges.emplace_back(b, en);
      range_names.push_back(name);
    }
    std::vector<size_t> order(ranges.size());
    for (size_t k = 0; k < order.size(); ++k) order[k] = k;
    std::sort(order.begin(), order.end(),
              [&](size_t a, size_t c) { return ranges[a] < ranges[c]; });
    for (size_t k = 1; k < order.size(); ++k)
      if (ranges[order[k]].first < ranges[order[k - 1]].second)
        Fail(f->path_, "safetensors entries " + range_names[order[k - 1]] + " and " +
                           range_names[order[k]] + " overlap");
  }
};

const char* TensorDTypeName(TensorDType t) {
  switch (t) {
    case TensorDType::kF32:
      return "F32";
    case TensorDType::kF16:
      return "F16";
    case TensorDType::kBF16:
      return "BF16";
    case TensorDType::kF64:
      return "F64";
    case TensorDType::kI64:
      return "I64";
    case TensorDType::kI32:
      return "I32";
    case TensorDType::kI16:
      return "I16";
    case TensorDType::kI8:
      return "I8";
    case TensorDType::kU8:
      return "U8";
    case TensorDType::kBool:
      return "BOOL";
  }
  return "?";
}

int TensorDTypeSize(TensorDType t) {
  switch (t) {
    case TensorDType::kF64:
    case TensorDType::kI64:
      return 8;
    case TensorDType::kF32:
    case TensorDType::kI32:
      return 4;
    case TensorDType::kF16:
    case TensorDType::kBF16:
    case TensorDType::kI16:
      return 2;
    default:
      return 1;
  }
}

int TensorDTypeSignificandBits(TensorDType t) {
  switch (t) {
    case TensorDType::kF64:
      return 53;
    case TensorDType::kF32:
      return 24;
    case TensorDType::kF16:
      return 11;
    case TensorDType::kBF16:
      return 8;
    default:
      return 0;
  }
}

TorchSaveLayout TorchSaveLayoutOf(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  unsigned char head[32];
  in.read(reinterpret_cast<char*>(head), sizeof(head));
  return LayoutOf(head, static_cast<size_t>(in.gcount()));
}

std::string TensorInfo::ShapeString() const { return ShapeText(shape); }

int64_t TensorInfo::numel() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

TensorFile TensorFile::Open(const std::string& path, const TensorFileOptions& options) {
  TensorFile f;
  f.path_ = path;
  f.map_ = MapFile(path);
  const unsigned char* d = f.map_->data;
  const size_t n = f.map_->size;
  const TorchSaveLayout layout = LayoutOf(d, n);
  if (layout == TorchSaveLayout::kZip) {
    f.format_ = "pth";
    TensorFileParser::Pth(&f, options);
  } else if (layout == TorchSaveLayout::kLegacy) {
    Fail(path,
         "PyTorch's legacy (pre-1.6) serialization (torch.save with "
         "_use_new_zipfile_serialization=False), which is not read; re-save it with a current "
         "PyTorch, which writes the zip format: torch.save(torch.load(f), f2)");
  } else if (n >= 2 && d[0] == 0x80 && d[1] <= 5) {
    Fail(path,
         "a pickle stream that is not a torch.save file (neither its zip format nor its "
         "legacy one)");
  } else {
    if (!options.root.empty())
      Fail(path, "safetensors has no nested entries (root \"" + options.root + "\" asked for)");
    f.format_ = "safetensors";
    TensorFileParser::Safetensors(&f, options);
  }
  return f;
}

std::vector<std::string> TensorFile::Names() const {
  std::vector<std::string> out;
  for (const auto& [k, v] : tensors_) out.push_back(k);
  return out;
}

const TensorInfo& TensorFile::Info(const std::string& name) const {
  auto it = tensors_.find(name);
  if (it == tensors_.end()) Fail(path_, "has no tensor \"" + name + "\"");
  return it->second;
}

template <typename S>
Tensor<S> TensorFile::Get(const std::string& name, const Shape* expected) const {
  const TensorInfo& info = Info(name);
  if (info.shape.size() > static_cast<size_t>(Shape::kMaxRank))
    Fail(path_, "tensor " + name + " has rank " + std::to_string(info.shape.size()) + " (> 4)");
  const Shape shape(info.shape.begin(), info.shape.end());
  if (expected != nullptr && *expected != shape)
    Fail(path_, "tensor " + name + " has shape " + shape.ToString() + ", expected " +
                    expected->ToString());
  Tensor<S> out = Tensor<S>::Uninitialized(shape);
  const int rank = static_cast<int>(info.shape.size());
  const int es = TensorDTypeSize(info.dtype);
  const int64_t n = info.numel();
  const bool contiguous = info.strides == RowMajorStrides(info.shape);
  if (contiguous && info.dtype == TensorDType::kF32 && std::is_same<S, float>::value) {
    std::memcpy(out.data(), info.data, n * sizeof(float));
  } else {
    std::vector<int64_t> idx(rank, 0);
    for (int64_t i = 0; i < n; ++i) {
      int64_t off = 0;
      for (int k = 0; k < rank; ++k) off += idx[k] * info.strides[k];
      out[i] = static_cast<S>(ElementAsDouble(info.dtype, info.data + off * es));
      for (int k = rank - 1; k >= 0; --k) {
        if (++idx[k] < info.shape[k]) break;
        idx[k] = 0;
      }
    }
  }
  // The copy is made: the kernel may drop these (clean, file-backed) pages from our RSS.
  if (n > 0 && contiguous) {
    const long page = sysconf(_SC_PAGESIZE);
    const uintptr_t b = reinterpret_cast<uintptr_t>(info.data), e = b + n * es;
    const uintptr_t pb = (b + page - 1) / page * page, pe = e / page * page;
    if (pe > pb) madvise(reinterpret_cast<void*>(pb), pe - pb, MADV_DONTNEED);
  }
  return out;
}

template Tensor<float> TensorFile::Get(const std::string&, const Shape*) const;
template Tensor<double> TensorFile::Get(const std::string&, const Shape*) const;

// ---------------------------------------------------------------------------------------------

bool StateDictReader::Check(const std::string& name, const Shape& expected) {
  taken_[name] = true;
  if (!file_.Has(name)) {
    missing_.push_back(name);
    return false;
  }
  const TensorInfo& info = file_.Info(name);
  const bool rank_ok = info.shape.size() <= static_cast<size_t>(Shape::kMaxRank);
  if (!rank_ok || Shape(info.shape.begin(), info.shape.end()) != expected) {
    mismatched_.push_back(name + " " + info.ShapeString() + " (expected " + expected.ToString() +
                          ")");
    return false;
  }
  return true;
}

template <typename S>
Tensor<S> StateDictReader::Take(const std::string& name, const Shape& expected) {
  return Check(name, expected) ? file_.Get<S>(name, &expected) : Tensor<S>(expected);
}

template Tensor<float> StateDictReader::Take(const std::string&, const Shape&);
template Tensor<double> StateDictReader::Take(const std::string&, const Shape&);

void StateDictReader::IgnorePrefix(const std::string& prefix) {
  for (const std::string& n : file_.Names())
    if (n.compare(0, prefix.size(), prefix) == 0) taken_[n] = true;
}

void StateDictReader::Finish() const {
  std::vector<std::string> unexpected;
  for (const std::string& n : file_.Names())
    if (!taken_.count(n)) unexpected.push_back(n);
  if (missing_.empty() && mismatched_.empty() && unexpected.empty()) return;
  auto list = [](const std::vector<std::string>& v) {
    std::string s;
    const size_t shown = std::min<size_t>(v.size(), 20);
    for (size_t k = 0; k < shown; ++k) s += (k ? ", " : "") + v[k];
    if (v.size() > shown) s += ", ... (" + std::to_string(v.size() - shown) + " more)";
    return s;
  };
  std::string msg = file_.path() + ": does not match the model:";
  if (!missing_.empty()) msg += " missing keys: " + list(missing_) + ";";
  if (!mismatched_.empty()) msg += " wrong shapes: " + list(mismatched_) + ";";
  if (!unexpected.empty()) msg += " unexpected keys: " + list(unexpected) + ";";
  msg.pop_back();
  throw TensorFileError(msg);
}

}  // namespace flowclas
