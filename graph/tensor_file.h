#ifndef FLOWCLAS_GRAPH_TENSOR_FILE_H_
#define FLOWCLAS_GRAPH_TENSOR_FILE_H_

// TensorFile: reading other people's weight files without Python — PyTorch `.pth` / `.ckpt`
// (torch.save's zip format) and safetensors.
//
//   TensorFile f = TensorFile::Open("dinov2_vits14_pretrain.pth");
//   Tensor<float> w = f.Get<float>("blocks.0.attn.qkv.weight");      // converted to float
//
//   TensorFileOptions o;  o.root = "state_dict";  o.prefix = "backbone.reins.";
//   TensorFile rein = TensorFile::Open("rein_dinov2l_city.pth", o);   // mmseg checkpoint
//
// Formats (chosen by the file's first bytes, not its name):
//
//   .pth   a zip archive (stored entries only; a compressed entry is refused) holding
//          <prefix>/data.pkl — a pickle of the saved object, each tensor a call
//          torch._utils._rebuild_tensor_v2(storage, offset, size, stride, ...) whose storage is a
//          persistent id ('storage', torch.FloatStorage, key, location, numel) — and
//          <prefix>/data/<key>, the raw little-endian storages.
//   safetensors   u64 little-endian header length N, N bytes of JSON
//          {name: {"dtype": "F32"|"F16"|"BF16"|..., "shape": [...], "data_offsets": [b, e]}},
//          then the data; offsets are relative to the end of the header.
//
// torch.save's legacy serialization (PyTorch < 1.6, or _use_new_zipfile_serialization=False) is
// not read: a pickle stream whose first object is the magic number 0x1950a86a20f9469cfc6c, then
// the storages back to back. Open() refuses it naming the format and how to re-save the file in
// the zip format. TorchSaveLayoutOf() tells the two layouts apart from a file's first bytes.
//
// The pickle is run by a restricted virtual machine that builds values and nothing else: it
// knows the opcodes of protocols 2-4 that state dicts and Lightning checkpoints use, accepts the
// globals collections.OrderedDict, torch._utils._rebuild_tensor_v2 / _rebuild_parameter /
// _rebuild_parameter_with_state and torch.<Type>Storage, and refuses any other global (say
// os.system) with an error naming it. No Python object is ever called; a "call" of an accepted
// global is interpreted by us. With `opaque_globals` (for a checkpoint's side entries such as
// hyper-parameters), other globals become inert placeholders instead — still never called.
//
// The file is memory-mapped once; Info() describes a tensor in place, Get<S>() converts it into
// a new Tensor<S> (F32, F16, BF16, F64 and the integer types, any strides) and then tells the
// kernel it may drop those file pages, so loading a model costs the model plus one tensor.
// Widening is exact: every F16 and BF16 value (subnormals, infinities, NaN included) is a float.
// Every inconsistency — truncated file, bad header, a header length larger than the file,
// overlapping or out-of-range data, an unknown dtype or opcode — is a TensorFileError naming
// the file and what is wrong.
//
// Loading into a model is strict, as PyTorch's load_state_dict(strict=True): StateDictReader
// collects every missing key, every shape that disagrees and, at Finish(), every key nobody took,
// and throws one error listing them all.

#include <cstdint>
#include <map>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "graph/tensor.h"

namespace flowclas {

class TensorFileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

enum class TensorDType { kF32, kF16, kBF16, kF64, kI64, kI32, kI16, kI8, kU8, kBool };
const char* TensorDTypeName(TensorDType t);  // "F32", "F16", ... (safetensors' spelling)
int TensorDTypeSize(TensorDType t);          // bytes per element
// p, the significand's bits with the implicit one: F64 53, F32 24, F16 11, BF16 8; 0 for the
// integer and bool types. Rounding a real to nearest in t is off by a factor 1 + d, |d| <= 2^-p
// (the unit roundoff), in t's normal range.
int TensorDTypeSignificandBits(TensorDType t);

// torch.save's two layouts, told apart by a file's first bytes (kNone: any other file, or one
// that cannot be read).
enum class TorchSaveLayout { kNone, kZip, kLegacy };
TorchSaveLayout TorchSaveLayoutOf(const std::string& path);

// A tensor as it sits in the mapped file: `data` points at element [0, ..., 0] (the storage
// offset already applied); element (i_0, ..., i_k) is at data + sum(i_j * strides[j]) elements.
struct TensorInfo {
  TensorDType dtype = TensorDType::kF32;
  std::vector<int64_t> shape;
  std::vector<int64_t> strides;  // in elements
  const unsigned char* data = nullptr;
  std::string ShapeString() const;  // "[3, 4]"
  int64_t numel() const;
};

struct TensorFileOptions {
  // Read the tensors found under this key of a .pth file's top-level dict ("state_dict" for
  // mmsegmentation and Lightning checkpoints). Empty: the top level is the state dict.
  std::string root;
  // Keep only the names that start with this prefix, stripped ("backbone.reins.").
  std::string prefix;
  // Unknown pickle globals become inert placeholders rather than an error (they are never
  // called). Tensors still need the accepted torch globals.
  bool opaque_globals = false;
};

class TensorFile {
 public:
  static TensorFile Open(const std::string& path, const TensorFileOptions& options = {});

  const std::string& path() const { return path_; }
  const char* format() const { return format_; }  // "pth" or "safetensors"
  std::vector<std::string> Names() const;         // sorted
  bool Has(const std::string& name) const { return tensors_.count(name) > 0; }
  size_t size() const { return tensors_.size(); }
  // Throws naming the file and the key when absent.
  const TensorInfo& Info(const std::string& name) const;
  // The tensor converted to S (rank <= 4). With `expected`, another shape is an error naming the
  // key and both shapes.
  template <typename S>
  Tensor<S> Get(const std::string& name, const Shape* expected = nullptr) const;
  template <typename S>
  Tensor<S> Get(const std::string& name, const Shape& expected) const {
    return Get<S>(name, &expected);
  }

  struct Mapping;  // the mmap()ed file (graph/tensor_file.cc)

 private:
  std::string path_;
  const char* format_ = "";
  std::shared_ptr<Mapping> map_;
  std::map<std::string, TensorInfo> tensors_;
  friend class TensorFileParser;
};

// Strict loading over one TensorFile:
//
//   StateDictReader r(file);
//   Tensor<float> w = r.Take<float>("norm.weight", Shape{384});   // records a missing / bad key
//   ...
//   r.Finish();   // throws listing every missing key, shape mismatch and unexpected key
//
// Ignore() marks keys that are known and deliberately unused (DINOv2's mask_token). Take() of a
// missing or mis-shaped key returns zeros of the expected shape; Check() records the key the same
// way without reading or allocating anything (for expected shapes a hostile file could inflate).
class StateDictReader {
 public:
  explicit StateDictReader(const TensorFile& file) : file_(file) {}
  template <typename S>
  Tensor<S> Take(const std::string& name, const Shape& expected);
  // True when the key is present with the expected shape; otherwise records it.
  bool Check(const std::string& name, const Shape& expected);
  bool Has(const std::string& name) const { return file_.Has(name); }
  void Ignore(const std::string& name) { taken_[name] = true; }
  // Every key starting with `prefix` counts as taken.
  void IgnorePrefix(const std::string& prefix);
  void Finish() const;

 private:
  const TensorFile& file_;
  std::map<std::string, bool> taken_;
  std::vector<std::string> missing_, mismatched_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_TENSOR_FILE_H_
