#ifndef FLOWCLAS_LAYERS_ALL_IN_ONE_H_
#define FLOWCLAS_LAYERS_ALL_IN_ONE_H_

// FrEIA's AllInOneBlock (FrEIA/modules/all_in_one_block.py) as anomalib's FastFlow builds it
// (create_fast_flow_block: AllInOneBlock(subnet_constructor=subnet_conv_func(k, hidden_ratio),
// affine_clamping=clamp, permute_soft=False), every other argument at FrEIA's default: SOFTPLUS
// global affine, global_affine_init 1, no conditioning, no householder reflections, no reverse
// pre-permutation, no GIN). One block is an affine coupling, a global affine map ("ActNorm")
// and a hard channel permutation:
//
//   x1 = x[:, :C1], x2 = x[:, C1:]        C1 = C - floor(C/2), C2 = floor(C/2)  (FrEIA
//   split_len1/2) a  = 0.1 subnet(x1)                   2 C2 channels; FrEIA scales the whole
//   subnet output by 0.1 s  = clamp tanh(a[:, :C2])            FrEIA's sub_jac (its clamp form, not
//   c tanh(r / c)) u  = [x1, x2 exp(s) + a[:, C2:]] v  = u * scale + offset               scale,
//   offset: 1 x C x 1 x 1 y  = v[:, perm]                       y[:, c] = v[:, perm[c]] (FrEIA:
//   conv2d by w_perm)
//
//   scale = 0.1 softplus_{beta=0.5}(global_scale),  softplus_beta(g) = log(1 + e^{beta g}) / beta
//   logdet per pixel = sum_c s + sum_c log scale_c
//
// FrEIA returns the log-det per image: the sum over pixels of this map (the coupling's sum_c s
// summed over pixels, plus n_pixels sum_c log scale_c).
//
// Initialisation, as FrEIA's: global_scale = 2 log(exp(0.5 * 10 * global_affine_init) - 1), so
// that e^{0.5 global_scale} = e^{5 init} - 1, softplus_0.5(global_scale) = 2 log(e^{5 init}) =
// 10 init and scale = global_affine_init (1 by default); global_offset = 0. The permutation is a
// uniform random one (FrEIA: np.random. permutation), here a Permutation child
// (layers/permutation.h) drawn from seed + block and saved with the model. The subnet
// (FastFlowSubnet) draws its weights from the flow's generator.
//
// Inverse (FrEIA's rev path): v = y[:, perm^-1], u = (v - offset) / scale, then
// x2 = (u2 - a[:, C2:]) exp(-s) with a, s from u1 = x1; logdet = -(sum_c s + sum_c log scale_c).
//
// How it runs: the coupling update with its log-det is the fused AffineUpdate op (graph/ops/
// affine_update.h, soft clamp kTanh), the global affine the fused ChannelAffine op (graph/ops/
// channel_affine.h, with log scale, which is also the log-det's term), the permutation a Gather.
//
// One difference from PyTorch: torch's Softplus returns its input unchanged where beta g > 20
// (its `threshold`); here softplus is exact everywhere. The two differ there by less than
// 2 e^-20 ~ 4e-9 at a global_scale above 40, i.e. by 1e-10 relative (global_affine_init = 1 gives
// global_scale ~ 9.99).

#include <cstdint>
#include <random>
#include <string>

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "layers/conv2d_layer.h"
#include "layers/flow_layer.h"
#include "layers/permutation.h"

namespace flowclas {

// FastFlow's subnet (anomalib's subnet_conv_func(kernel_size, hidden_ratio)), with biases:
//   a = conv_k(hid -> out)( ReLU( conv_k(in -> hid)(x) ) ),   hid = int(in * hidden_ratio)
// 'same' padding (anomalib pads with ZeroPad2d(k // 2) for odd k), both convs initialised as
// torch.nn.Conv2d's default (layers/conv2d_layer.h ConvInit::kPyTorchDefault).
template <typename T>
class FastFlowSubnet : public LayerBase<FastFlowSubnet<T>, T> {
 public:
  FastFlowSubnet(int64_t in_channels, int64_t out_channels, int kernel, double hidden_ratio,
                 std::mt19937_64* rng);
  std::string Name() const override { return "FastFlowSubnet"; }
  template <typename X>
  X Apply(const X& x, const ParamList<X>& p) const;

  // int(in * hidden_ratio), as Python truncates it.
  static int64_t HiddenChannels(int64_t in_channels, double hidden_ratio) {
    return static_cast<int64_t>(static_cast<double>(in_channels) * hidden_ratio);
  }

 private:
  Conv2dLayer<T>* c1_;
  Conv2dLayer<T>* c2_;
};

struct AllInOneOptions {
  int kernel = 3;                 // the subnet's convolutions, odd
  double hidden_ratio = 1.0;      // the subnet's hidden channels per input channel
  double clamp = 2.0;             // FrEIA's affine_clamping
  double global_affine_init = 1;  // the global scale at initialisation
};

template <typename T>
class AllInOne : public FlowLayerBase<AllInOne<T>, T> {
 public:
  // The subnet's weights come from *rng, the permutation from permutation_seed.
  AllInOne(int64_t channels, const AllInOneOptions& options, uint64_t permutation_seed,
           std::mt19937_64* rng);

  std::string Name() const override { return "AllInOne"; }
  int64_t c1() const { return c1_; }
  int64_t c2() const { return c2_; }
  const AllInOneOptions& options() const { return options_; }
  const FastFlowSubnet<T>& subnet() const { return *subnet_; }
  const Permutation<T>& permutation() const { return *permutation_; }

  // FrEIA's initial global_scale: 2 log(exp(0.5 * 10 * global_affine_init) - 1).
  static double InitialGlobalScale(double global_affine_init);
  // log scale = log(0.1 softplus_{0.5}(global_scale)) = log(0.2 softplus(0.5 global_scale)).
  template <typename X>
  static X LogScale(const X& global_scale) {
    return Log(MulScalar(Softplus(MulScalar(global_scale, 0.5)), 0.2));
  }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 private:
  // The coupling's {u, logdet} (forward) or {x, logdet} (inverse) from its input.
  template <typename X>
  FlowResult<X> Coupling(const X& in, const ParamList<X>& p, bool inverse) const;
  void CheckShape(const Shape& shape, const char* who) const;

  int64_t c1_, c2_;
  AllInOneOptions options_;
  FastFlowSubnet<T>* subnet_;
  Permutation<T>* permutation_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_ALL_IN_ONE_H_
