#include "layers/subnets.h"

#include <stdexcept>

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"

namespace flowclas {

template <typename T>
ResidualSubnet<T>::ResidualSubnet(int64_t in_channels, int64_t out_channels, std::mt19937_64* rng) {
  const int64_t c = in_channels, hidden = in_channels;
  auto conv = [&](int64_t in, int64_t out, int k, ConvInit init) {
    return std::make_unique<Conv2dLayer<T>>(
        Conv2dLayerOptions{.in_channels = in, .out_channels = out, .kernel = k, .bias = false,
                           .init = init},
        rng);
  };
  // Each nK is GroupNorm(1, C) followed by ReLU, fused into one op (GroupNormRelu).
  auto norm_relu = [](int64_t channels) {
    return std::make_unique<GroupNormLayer<T>>(channels, /*groups=*/1, /*eps=*/1e-5, /*relu=*/true);
  };
  // Child order = parameter order = the ParamList slices used in Apply (0..6).
  n1_ = this->AddChild("n1", norm_relu(c));
  c1_ = this->AddChild("c1", conv(c, c, 3, ConvInit::kPyTorchDefault));
  n2_ = this->AddChild("n2", norm_relu(c));
  c2_ = this->AddChild("c2", conv(c, hidden, 1, ConvInit::kPyTorchDefault));
  n3_ = this->AddChild("n3", norm_relu(hidden));
  c3_ = this->AddChild("c3", conv(hidden, hidden, 3, ConvInit::kPyTorchDefault));
  out_ = this->AddChild("out", conv(hidden, out_channels, 1, ConvInit::kZero));
}

template <typename T>
template <typename X>
X ResidualSubnet<T>::Apply(const X& x, const ParamList<X>& p) const {
  X h = c1_->Forward(n1_->Forward(x, this->ChildParams(p, 0)), this->ChildParams(p, 1));
  h = c2_->Forward(n2_->Forward(h, this->ChildParams(p, 2)), this->ChildParams(p, 3));
  h = c3_->Forward(n3_->Forward(h, this->ChildParams(p, 4)), this->ChildParams(p, 5));
  return out_->Forward(Add(h, x), this->ChildParams(p, 6));
}

template <typename T>
SimpleSubnet<T>::SimpleSubnet(int64_t in_channels, int64_t out_channels, int kernel,
                              std::mt19937_64* rng) {
  c1_ = this->AddChild("c1", std::make_unique<Conv2dLayer<T>>(
                                 Conv2dLayerOptions{.in_channels = in_channels,
                                                    .out_channels = out_channels,
                                                    .kernel = kernel},
                                 rng));
  c2_ = this->AddChild("c2", std::make_unique<Conv2dLayer<T>>(
                                 Conv2dLayerOptions{.in_channels = out_channels,
                                                    .out_channels = out_channels,
                                                    .kernel = kernel,
                                                    .init = ConvInit::kZero},
                                 rng));
}

template <typename T>
template <typename X>
X SimpleSubnet<T>::Apply(const X& x, const ParamList<X>& p) const {
  return c2_->Forward(Relu(c1_->Forward(x, this->ChildParams(p, 0))), this->ChildParams(p, 1));
}

int64_t SubnetHiddenChannels(SubnetKind kind, int64_t in_channels, int64_t out_channels) {
  return kind == SubnetKind::kResidual ? in_channels : out_channels;
}

template <typename T>
SubnetFactory<T> MakeSubnetFactory(SubnetKind kind, std::mt19937_64* rng) {
  if (kind == SubnetKind::kSimple)
    return [rng](int64_t in, int64_t out, int block) -> std::unique_ptr<Layer<T>> {
      return std::make_unique<SimpleSubnet<T>>(in, out, block % 2 == 0 ? 3 : 1, rng);
    };
  return [rng](int64_t in, int64_t out, int) -> std::unique_ptr<Layer<T>> {
    return std::make_unique<ResidualSubnet<T>>(in, out, rng);
  };
}

FLOWCLAS_INSTANTIATE_LAYER(ResidualSubnet)
FLOWCLAS_INSTANTIATE_LAYER(SimpleSubnet)
template SubnetFactory<float> MakeSubnetFactory(SubnetKind, std::mt19937_64*);
template SubnetFactory<double> MakeSubnetFactory(SubnetKind, std::mt19937_64*);

}  // namespace flowclas
