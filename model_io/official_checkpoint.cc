#include "model_io/official_checkpoint.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <utility>
#include <vector>

#include "graph/archive.h"

namespace flowclas::model_io {

namespace {

const std::string kNorm = "model.norms.0.";
const std::string kFlow = "model.flow_blocks.0.module_list.";
const std::string kBase = "model.base_dists.0.";
const std::string kProj = "model.proj_heads.0.";
const std::string kSeg = "model.seg_heads.0.";
// The Lightning module's own buffers: known, and not part of the model.
const char* const kLightningOnly[] = {"prev_loss", "image_threshold.value",
                                      "pixel_threshold.value"};
// The official residual subnet's modules and ours, in order.
const std::pair<const char*, const char*> kSubnet[] = {
    {"gn1", "n1"}, {"conv1", "c1"}, {"gn2", "n2"},      {"conv2", "c2"},
    {"gn3", "n3"}, {"conv3", "c3"}, {"conv_out", "out"}};

[[noreturn]] void Fail(const TensorFile& file, const std::string& what) {
  throw TensorFileError(file.path() + ": " + what);
}

bool StartsWith(const std::string& s, const std::string& prefix) {
  return s.compare(0, prefix.size(), prefix) == 0;
}

// A size read from the file, bounded so that a hostile file cannot ask for an absurd model.
int64_t Plausible(const TensorFile& file, int64_t value, int64_t most, const std::string& what) {
  if (value < 1 || value > most)
    Fail(file,
         what + " = " + std::to_string(value) + " is outside [1, " + std::to_string(most) + "]");
  return value;
}

// The shape of a key the architecture is read from (its absence: not a FlowCLAS checkpoint).
const std::vector<int64_t>& ShapeOf(const TensorFile& file, const std::string& key) {
  if (!file.Has(key)) Fail(file, "not a FlowCLAS checkpoint: no \"" + key + "\" in its state_dict");
  return file.Info(key).shape;
}

// Fills an archive under our names from the official entries, through one StateDictReader so that
// every missing key, wrong shape and unexpected key is reported together; value-level problems
// (permutations, flags) are collected apart and reported after the structural ones.
class KeyMap {
 public:
  KeyMap(const TensorFile& file, Archive* archive) : file_(file), reader_(file), out_(archive) {}

  // official [file_shape] -> ours, reshaped to our_shape (same element count). Nothing is
  // allocated for a key that is missing or mis-shaped (it is reported at Finish()).
  void Put(const std::string& official, const Shape& file_shape, const std::string& ours,
           const Shape& our_shape) {
    if (reader_.Check(official, file_shape))
      out_->PutTensor(ours, file_.Get<float>(official, file_shape).Reshaped(our_shape));
  }
  void Put(const std::string& official, const Shape& shape, const std::string& ours) {
    Put(official, shape, ours, shape);
  }
  // A scalar entry's value (0 when missing or misshapen: already reported).
  double Scalar(const std::string& official) { return reader_.Take<double>(official, Shape{})[0]; }
  // An index vector's entries; one outside [0, n), not whole (or not a number) reads as -1.
  std::vector<int64_t> Indices(const std::string& official, int64_t n) {
    const Tensor<double> t = reader_.Take<double>(official, Shape{n});
    std::vector<int64_t> v(n);
    for (int64_t i = 0; i < n; ++i)
      v[i] = t[i] >= 0 && t[i] < n && t[i] == std::floor(t[i]) ? static_cast<int64_t>(t[i]) : -1;
    return v;
  }
  void Ignore(const std::string& key) { reader_.Ignore(key); }
  void Problem(const std::string& what) { problems_.push_back(what); }

  void Finish() {
    reader_.Finish();
    if (problems_.empty()) return;
    std::string msg;
    for (const std::string& p : problems_) msg += (msg.empty() ? "" : "; ") + p;
    Fail(file_, msg);
  }

 private:
  const TensorFile& file_;
  StateDictReader reader_;
  Archive* out_;
  std::vector<std::string> problems_;
};

void MapPermutation(KeyMap* map, const std::string& at, int64_t c, const std::string& ours,
                    Archive* archive) {
  const std::vector<int64_t> perm = map->Indices(at + "perm", c);
  const std::vector<int64_t> inv = map->Indices(at + "perm_inv", c);
  std::vector<bool> seen(c, false);
  bool is_perm = true, inverse = true;
  for (int64_t i = 0; i < c && is_perm; ++i) {
    is_perm = perm[i] >= 0 && !seen[perm[i]];
    if (is_perm) {
      seen[perm[i]] = true;
      inverse = inverse && inv[perm[i]] == i;
    }
  }
  if (!is_perm)
    map->Problem(at + "perm is not a permutation of " + std::to_string(c) + " channels");
  else if (!inverse)
    map->Problem(at + "perm_inv is not the inverse of " + at + "perm");
  archive->PutInts(ours, perm);
}

std::string Number(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*g", digits, v);
  return buf;
}

// How far from e = -C/2 log 2 pi a stored log_normalizer may be, relative to |e|. The official
// code evaluates -0.5 * C * torch.log(torch.tensor(2 pi)) in precision P: float32 (torch's
// default) or, when the stored dtype is coarser, that dtype (a model built in bf16 computes it in
// bf16; one built in float32 and cast to bf16 rounds once more, at most u_bf16, which the bf16
// bound covers). With u = 2^-p, P's unit roundoff, each rounding a factor 1 + d with |d| <= u and
// the log faithful (within one ulp, |d| <= 2u):
//   log fl(2 pi) = log 2 pi + h,  |h| = |log(1 + d1)| <= u / (1 - u)
//   w = -C/2 (log 2 pi + h)(1 + d2)(1 + d3),  |d2| <= 2u, |d3| <= u
//   |w - e| / |e| <= g - 1 + g u / ((1 - u) log 2 pi),  g = (1 + 2u)(1 + u).
// A value outside the bound was not computed for this C.
double LogNormalizerTolerance(int significand_bits) {
  const double u = std::ldexp(1.0, -significand_bits);
  const double g = (1 + 2 * u) * (1 + u);
  return g - 1 + g * u / ((1 - u) * std::log(2 * M_PI));
}

// True when v has at most `bits` significant bits: it is a value of a type with a `bits`-bit
// significand (8: bf16, 11: fp16), exactly.
bool HoldsOnly(double v, int bits) {
  int exponent = 0;
  const double scaled = std::ldexp(std::frexp(v, &exponent), bits);
  return scaled == std::nearbyint(scaled);
}

// The base's log_normalizer, checked at the precision it was computed in: its dtype's, or a
// coarser one that the value itself shows. A float32 that holds exactly a bf16 (or fp16) value
// was computed in that type and cast back (a model kept in bf16, then .float()); the chance that
// a float32 computation lands on one is 2^-16 (2^-13).
void CheckLogNormalizer(const TensorFile& file, KeyMap* map, int64_t c) {
  const std::string key = kBase + "log_normalizer";
  const double stored = map->Scalar(key);
  if (!file.Has(key)) return;  // reported as missing
  const TensorDType dtype = file.Info(key).dtype;
  const int bits = TensorDTypeSignificandBits(dtype);
  if (bits == 0) {
    map->Problem(key + " is stored as " + TensorDTypeName(dtype) +
                 ", not as a floating-point number");
    return;
  }
  TensorDType evaluated =
      bits < TensorDTypeSignificandBits(TensorDType::kF32) ? dtype : TensorDType::kF32;
  for (const TensorDType half : {TensorDType::kBF16, TensorDType::kF16})
    if (TensorDTypeSignificandBits(half) < TensorDTypeSignificandBits(evaluated) &&
        HoldsOnly(stored, TensorDTypeSignificandBits(half))) {
      evaluated = half;
      break;
    }
  const double expected = -0.5 * static_cast<double>(c) * std::log(2 * M_PI);
  const double tolerance =
      LogNormalizerTolerance(TensorDTypeSignificandBits(evaluated)) * std::abs(expected);
  if (!(std::abs(stored - expected) <= tolerance))  // NaN fails too
    map->Problem(key + " is " + Number(stored, 17) + " (" + TensorDTypeName(dtype) +
                 "), not -C/2 log 2 pi = " + Number(expected, 15) +
                 " for C = " + std::to_string(c) + ": more than " + Number(tolerance, 3) +
                 " away, the most a computation in " + TensorDTypeName(evaluated) +
                 " can be off by");
}

Archive MapStateDict(const TensorFile& file, const FlowClasModelOptions& o) {
  Archive a;
  KeyMap map(file, &a);
  const int64_t c = o.flow.channels, c1 = c - c / 2, c2 = c / 2;
  map.Put(kNorm + "weight", Shape{c}, "norm.weight");
  map.Put(kNorm + "bias", Shape{c}, "norm.bias");
  for (int l = 0; l < o.flow.blocks; ++l) {
    const std::string ours = "flow." + std::to_string(l) + ".";
    const std::string actnorm = kFlow + std::to_string(3 * l) + ".";
    map.Put(actnorm + "loc", Shape{1, c, 1, 1}, ours + "actnorm.b");
    map.Put(actnorm + "log_scale", Shape{1, c, 1, 1}, ours + "actnorm.log_s");
    if (map.Scalar(actnorm + "is_initialized") == 0 && file.Has(actnorm + "is_initialized"))
      map.Problem(actnorm + "is_initialized is false (an untrained flow)");
    a.PutInts(ours + "actnorm.initialised", {1});
    MapPermutation(&map, kFlow + std::to_string(3 * l + 1) + ".", c, ours + "permute.perm", &a);
    const std::string subnet = kFlow + std::to_string(3 * l + 2) + ".subnet.";
    const Shape conv_shapes[] = {Shape{c1, c1, 3, 3}, Shape{c1, c1, 1, 1}, Shape{c1, c1, 3, 3},
                                 Shape{2 * c2, c1, 1, 1}};
    int conv = 0;
    for (const auto& [theirs, mine] : kSubnet) {
      const std::string from = subnet + theirs + ".", to = ours + "coupling.subnet." + mine + ".";
      if (theirs[0] == 'g') {  // GroupNorm(1, C1)
        map.Put(from + "weight", Shape{c1}, to + "weight");
        map.Put(from + "bias", Shape{c1}, to + "bias");
      } else {
        map.Put(from + "weight", conv_shapes[conv++], to + "weight");
      }
    }
  }
  map.Put(kBase + "mu", Shape{c}, "base.mu", Shape{1, c, 1, 1});
  map.Put(kBase + "log_scale", Shape{c}, "base.log_sigma", Shape{1, c, 1, 1});
  CheckLogNormalizer(file, &map, c);
  const int64_t p = o.projection_channels;
  map.Put(kProj + "weight", Shape{p, c, 1, 1}, "proj.conv.weight");
  map.Put(kProj + "bias", Shape{p}, "proj.conv.bias");
  if (o.num_classes > 0) {
    const int64_t mid = c / 2, k = o.num_classes;
    map.Put(kSeg + "0.weight", Shape{mid, c, 3, 3}, "seg.conv1.weight");
    map.Put(kSeg + "0.bias", Shape{mid}, "seg.conv1.bias");
    for (const char* name : {"weight", "bias", "running_mean", "running_var"})
      map.Put(kSeg + "1." + name, Shape{mid}, std::string("seg.bn.") + name);
    const double batches = map.Scalar(kSeg + "1.num_batches_tracked");
    a.PutInts("seg.bn.num_batches_tracked",
              {batches >= 0 && batches < 1e18 ? static_cast<int64_t>(batches) : 0});
    map.Put(kSeg + "3.weight", Shape{k, mid, 1, 1}, "seg.conv2.weight");
    map.Put(kSeg + "3.bias", Shape{k}, "seg.conv2.bias");
  }
  for (const char* key : kLightningOnly) map.Ignore(key);
  map.Finish();
  return a;
}

}  // namespace

bool IsTorchCheckpoint(const std::string& path) {
  return TorchSaveLayoutOf(path) != TorchSaveLayout::kNone;
}

FlowClasModelOptions OfficialArchitecture(const TensorFile& file) {
  FlowClasModelOptions o;
  const std::vector<int64_t>& norm = ShapeOf(file, kNorm + "weight");
  if (norm.size() != 1) Fail(file, kNorm + "weight is not a vector");
  o.flow.channels = Plausible(file, norm[0], 8192, "C (" + kNorm + "weight)");
  if (o.flow.channels % 2 != 0)
    Fail(file, "C = " + std::to_string(o.flow.channels) +
                   " is odd: FrEIA's coupling splits round(C/2) channels, ours C - C/2");
  int64_t modules = 0;
  for (const std::string& key : file.Names()) {
    if (!StartsWith(key, kFlow)) continue;
    if (key.find(".subnet.net.") != std::string::npos)
      Fail(file, "the flow has FrEIA's 'simple' subnet (" + key +
                     "); only the residual subnet (subnet_type: residual, as in the released "
                     "models) is supported");
    modules = std::max<int64_t>(modules, std::atoll(key.c_str() + kFlow.size()) + 1);
  }
  if (modules == 0) Fail(file, "not a FlowCLAS checkpoint: no \"" + kFlow + "*\" entries");
  // A partial block's keys show as missing.
  o.flow.blocks = static_cast<int>(
      Plausible(file, (modules + 2) / 3, 256, "the number of flow blocks (" + kFlow + "*)"));
  o.flow.subnet = SubnetKind::kResidual;
  o.flow.coupling = CouplingOptions{};  // clamp 2, c tanh(s): AffineCouplingOneSided, "TANH"
  const std::vector<int64_t>& proj = ShapeOf(file, kProj + "weight");
  if (proj.empty()) Fail(file, kProj + "weight is a scalar");
  o.projection_channels = Plausible(file, proj[0], 8192, "C' (" + kProj + "weight)");
  o.num_classes = 0;
  if (file.Has(kSeg + "3.weight")) {
    const std::vector<int64_t>& seg = file.Info(kSeg + "3.weight").shape;
    if (seg.empty()) Fail(file, kSeg + "3.weight is a scalar");
    o.num_classes = Plausible(file, seg[0], 8192, "K (" + kSeg + "3.weight)");
  }
  return o;
}

std::unique_ptr<FlowClasModel<float>> ModelFromOfficialCheckpoint(const std::string& path) {
  TensorFileOptions options;
  options.root = "state_dict";
  options.opaque_globals = true;  // hyper_parameters, callbacks, loops: never read, never called
  const TensorFile file = TensorFile::Open(path, options);
  const FlowClasModelOptions architecture = OfficialArchitecture(file);
  const Archive state = MapStateDict(file, architecture);
  auto model = std::make_unique<FlowClasModel<float>>(architecture);
  model->Load(state);
  model->set_training(false);
  return model;
}

}  // namespace flowclas::model_io
