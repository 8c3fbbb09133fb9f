#include "layers/all_in_one.h"

#include <cmath>
#include <stdexcept>

#include "graph/ops/affine_update.h"
#include "graph/ops/channel_affine.h"
#include "graph/ops/channels.h"
#include "graph/ops/reduce.h"
#include "layers/flow_registry.h"

namespace flowclas {

template <typename T>
FastFlowSubnet<T>::FastFlowSubnet(int64_t in_channels, int64_t out_channels, int kernel,
                                  double hidden_ratio, std::mt19937_64* rng) {
  const int64_t hidden = HiddenChannels(in_channels, hidden_ratio);
  c1_ = this->AddChild(
      "c1",
      std::make_unique<Conv2dLayer<T>>(
          Conv2dLayerOptions{.in_channels = in_channels, .out_channels = hidden, .kernel = kernel},
          rng));
  c2_ = this->AddChild(
      "c2",
      std::make_unique<Conv2dLayer<T>>(
          Conv2dLayerOptions{.in_channels = hidden, .out_channels = out_channels, .kernel = kernel},
          rng));
}

template <typename T>
template <typename X>
X FastFlowSubnet<T>::Apply(const X& x, const ParamList<X>& p) const {
  return c2_->Forward(Relu(c1_->Forward(x, this->ChildParams(p, 0))), this->ChildParams(p, 1));
}

template <typename T>
AllInOne<T>::AllInOne(int64_t channels, const AllInOneOptions& options, uint64_t permutation_seed,
                      std::mt19937_64* rng)
    : c1_(channels - channels / 2), c2_(channels / 2), options_(options) {
  if (c2_ < 1)
    throw std::invalid_argument("AllInOne: needs at least 2 channels, got " +
                                std::to_string(channels));
  // Parameter order: global_scale, global_offset, then the subnet's (c1, c2: weight, bias).
  this->AddParameter("global_scale",
                     Tensor<T>(Shape{1, channels, 1, 1},
                               static_cast<T>(InitialGlobalScale(options.global_affine_init))));
  this->AddParameter("global_offset", Tensor<T>(Shape{1, channels, 1, 1}));
  subnet_ = this->AddChild("subnet", std::make_unique<FastFlowSubnet<T>>(
                                         c1_, 2 * c2_, options.kernel, options.hidden_ratio, rng));
  permutation_ =
      this->AddChild("permute", std::make_unique<Permutation<T>>(channels, permutation_seed));
}

template <typename T>
double AllInOne<T>::InitialGlobalScale(double global_affine_init) {
  return 2.0 * std::log(std::exp(0.5 * 10.0 * global_affine_init) - 1.0);
}

template <typename T>
void AllInOne<T>::CheckShape(const Shape& shape, const char* who) const {
  if (shape.rank() != 4 || shape[1] != c1_ + c2_)
    ThrowShapeError(who, "expects B x " + std::to_string(c1_ + c2_) + " x H x W", shape);
}

template <typename T>
template <typename X>
FlowResult<X> AllInOne<T>::Coupling(const X& in, const ParamList<X>& p, bool inverse) const {
  const X a = MulScalar(subnet_->Forward(Slice(in, 1, 0, c1_), this->ChildParams(p, 0)), 0.1);
  auto [out, logdet] = AffineUpdate(
      in, a,
      AffineUpdateOptions{{.clamp = options_.clamp, .clamp_kind = SoftClampKind::kTanh}, inverse});
  return {std::move(out), std::move(logdet)};
}

template <typename T>
template <typename X>
FlowResult<X> AllInOne<T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  CheckShape(x.shape(), "AllInOne");
  const X log_scale = LogScale(p[0]);
  const FlowResult<X> u = Coupling(x, p, /*inverse=*/false);
  // ChannelAffine's inverse direction is u * exp(log_scale) + offset.
  const X v = ChannelAffine(u.y, p[1], log_scale, /*inverse=*/true);
  const X y = permutation_->Forward(v, this->ChildParams(p, 1)).y;
  return {y, Add(u.logdet, Sum(log_scale, {1}, /*keepdim=*/true))};
}

template <typename T>
template <typename X>
FlowResult<X> AllInOne<T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  CheckShape(y.shape(), "AllInOne::Inverse");
  const X log_scale = LogScale(p[0]);
  const X v = permutation_->Inverse(y, this->ChildParams(p, 1)).y;
  // (v - offset) * exp(-log_scale).
  const X u = ChannelAffine(v, p[1], log_scale, /*inverse=*/false);
  const FlowResult<X> x = Coupling(u, p, /*inverse=*/true);
  return {x.y, Sub(x.logdet, Sum(log_scale, {1}, /*keepdim=*/true))};
}

FLOWCLAS_INSTANTIATE_LAYER(FastFlowSubnet)
FLOWCLAS_INSTANTIATE_FLOW_LAYER(AllInOne)

namespace {

constexpr int kMaxKernel = 31;
constexpr double kMaxHiddenRatio = 64;

template <typename V>
void AllInOneFields(V& v, AllInOneOptions& o) {
  v("kernel", o.kernel, "the subnet's convolution size (odd; FastFlow: 3, or 1 on odd steps)");
  v("hidden_ratio", o.hidden_ratio, "the subnet's hidden channels: int(C1 * hidden_ratio)");
  v("clamp", o.clamp, "FrEIA's affine_clamping c of s = c tanh(0.1 a)");
  v("global_affine_init", o.global_affine_init, "the global scale at initialisation");
}

std::string CheckAllInOne(const AllInOneOptions& o, int64_t channels) {
  // Upper bounds far above any use, so that a typo fails here rather than in the allocator.
  if (o.kernel < 1 || o.kernel % 2 != 1 || o.kernel > kMaxKernel)
    return "option kernel: must be odd, from 1 to " + std::to_string(kMaxKernel) + ", got " +
           OptionText(int64_t{o.kernel});
  if (!(o.hidden_ratio > 0 && o.hidden_ratio <= kMaxHiddenRatio))
    return "option hidden_ratio: must be in (0, " + OptionText(kMaxHiddenRatio) + "], got " +
           OptionText(o.hidden_ratio);
  if (!(o.clamp > 0)) return "option clamp: must be > 0, got " + OptionText(o.clamp);
  // exp(5 init) overflows a double past init ~ 141; a scale of 100 is already absurd.
  if (!(o.global_affine_init > 0 && o.global_affine_init <= 100))
    return "option global_affine_init: must be in (0, 100], got " +
           OptionText(o.global_affine_init);
  if (channels == 1) return "needs at least 2 channels to split, got 1";
  const int64_t c1 = channels - channels / 2;
  if (channels >= 2 && FastFlowSubnet<float>::HiddenChannels(c1, o.hidden_ratio) < 1)
    return "option hidden_ratio: int(C1 * hidden_ratio) = int(" + std::to_string(c1) + " * " +
           OptionText(o.hidden_ratio) + ") gives no hidden channels";
  return "";
}

}  // namespace

const FlowLayerType& AllInOneType() {
  static const FlowLayerType type = MakeFlowLayerType<AllInOneOptions>(
      {"all_in_one", "all_in_one",
       "FrEIA's AllInOneBlock as FastFlow uses it: affine coupling with a conv subnet, global "
       "affine, random permutation (drawn from seed + block)"},
      [](auto& v, AllInOneOptions& o) { AllInOneFields(v, o); }, CheckAllInOne,
      [](auto tag, const AllInOneOptions& o, const FlowLayerBuild& b) {
        using T = typename decltype(tag)::type;
        return std::make_unique<AllInOne<T>>(b.channels, o, b.seed + b.block, b.rng);
      });
  return type;
}

}  // namespace flowclas
