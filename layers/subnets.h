#ifndef FLOWCLAS_LAYERS_SUBNETS_H_
#define FLOWCLAS_LAYERS_SUBNETS_H_

// The coupling subnets: x1 (C1 channels) -> a (2 C2 channels: s_raw, then t).
//
// ResidualSubnet [official default, "residual"] — pre-activation residual, every conv without bias:
//   h = 3x3(C1 -> C1)( ReLU(GN(x1)) )
//   h = 1x1(C1 -> hid)( ReLU(GN(h)) )
//   h = 3x3(hid -> hid)( ReLU(GN(h)) )
//   a = 1x1(hid -> 2 C2)( h + x1 )          zero-initialised: the flow starts as the identity
// GN = GroupNorm(1 group) with per-channel affine; hid = C1 (hidden ratio 1), so h + x1 is defined.
// Each ReLU(GN(.)) runs as one fused op (GroupNormRelu, graph/ops/norm_layers.h).
//
// SimpleSubnet [FastFlow-style option, "simple"] — with biases:
//   a = conv_k(2 C2 -> 2 C2)( ReLU(conv_k(C1 -> 2 C2)(x1)) ),  last conv zero-initialised,
//   k = 3 on even blocks, 1 on odd blocks.
//
// A subnet is injected into a coupling through a SubnetFactory, so a new subnet is one class and a
// factory; MakeSubnetFactory builds the two here by kind.

#include <functional>
#include <memory>
#include <random>
#include <string>

#include "graph/enum_names.h"
#include "layers/conv2d_layer.h"
#include "layers/norm_layers.h"

namespace flowclas {

// (in_channels, out_channels, block index) -> subnet.
template <typename T>
using SubnetFactory =
    std::function<std::unique_ptr<Layer<T>>(int64_t in_channels, int64_t out_channels, int block)>;

template <typename T>
class ResidualSubnet : public LayerBase<ResidualSubnet<T>, T> {
 public:
  ResidualSubnet(int64_t in_channels, int64_t out_channels, std::mt19937_64* rng);
  std::string Name() const override { return "ResidualSubnet"; }
  template <typename X>
  X Apply(const X& x, const ParamList<X>& p) const;

 private:
  GroupNormLayer<T>* n1_;
  Conv2dLayer<T>* c1_;
  GroupNormLayer<T>* n2_;
  Conv2dLayer<T>* c2_;
  GroupNormLayer<T>* n3_;
  Conv2dLayer<T>* c3_;
  Conv2dLayer<T>* out_;
};

template <typename T>
class SimpleSubnet : public LayerBase<SimpleSubnet<T>, T> {
 public:
  SimpleSubnet(int64_t in_channels, int64_t out_channels, int kernel, std::mt19937_64* rng);
  std::string Name() const override { return "SimpleSubnet"; }
  template <typename X>
  X Apply(const X& x, const ParamList<X>& p) const;

 private:
  Conv2dLayer<T>* c1_;
  Conv2dLayer<T>* c2_;
};

enum class SubnetKind { kResidual, kSimple };

template <>
struct EnumNames<SubnetKind> {
  static constexpr NamedValue<SubnetKind> kTable[] = {{SubnetKind::kResidual, "residual"},
                                                      {SubnetKind::kSimple, "simple"}};
};

// The width of a subnet's hidden layers, from in_channels to out_channels: residual hid =
// in_channels (hidden ratio 1), simple its first conv's output, out_channels. (The spline
// coupling divides its bin logits by its square root, as nflows does by sqrt(hidden).)
int64_t SubnetHiddenChannels(SubnetKind kind, int64_t in_channels, int64_t out_channels);

// The factory draws initial weights from *rng (which must outlive it).
template <typename T>
SubnetFactory<T> MakeSubnetFactory(SubnetKind kind, std::mt19937_64* rng);

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_SUBNETS_H_
