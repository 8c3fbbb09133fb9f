#ifndef FLOWCLAS_LAYERS_CONV2D_LAYER_H_
#define FLOWCLAS_LAYERS_CONV2D_LAYER_H_

// Conv2dLayer: a k x k 'same' convolution (graph/ops/conv2d.h) with its weight and optional bias.
//
//   weight: Cout x Cin x k x k     bias: Cout (when options.bias)
//
// Initialisations:
//   kPyTorchDefault      weight, bias ~ U(-1/sqrt(fan_in), 1/sqrt(fan_in)), fan_in = Cin k^2
//                        (torch.nn.Conv2d's kaiming_uniform_(a = sqrt 5))
//   kZero                weight = 0, bias = 0 (the subnet's last conv: the flow starts as identity)
//   kKaimingNormalFanOut weight ~ N(0, 2 / (Cout k^2)), bias = 0 (FlowCLAS projection head)

#include <random>

#include "layers/layer.h"

namespace flowclas {

enum class ConvInit { kPyTorchDefault, kZero, kKaimingNormalFanOut };

struct Conv2dLayerOptions {
  int64_t in_channels = 1;
  int64_t out_channels = 1;
  int kernel = 1;  // odd
  bool bias = true;
  ConvInit init = ConvInit::kPyTorchDefault;
};

template <typename T>
class Conv2dLayer : public LayerBase<Conv2dLayer<T>, T> {
 public:
  Conv2dLayer(const Conv2dLayerOptions& options, std::mt19937_64* rng);

  std::string Name() const override { return "Conv2d"; }
  const Conv2dLayerOptions& options() const { return options_; }

  template <typename X>
  X Apply(const X& x, const ParamList<X>& p) const;

 private:
  Conv2dLayerOptions options_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_CONV2D_LAYER_H_
