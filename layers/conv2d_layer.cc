#include "layers/conv2d_layer.h"

#include <cmath>
#include <stdexcept>

#include "graph/ops/conv2d.h"

namespace flowclas {

template <typename T>
Conv2dLayer<T>::Conv2dLayer(const Conv2dLayerOptions& options, std::mt19937_64* rng)
    : options_(options) {
  if (options.kernel % 2 != 1)
    throw std::invalid_argument("Conv2dLayer: kernel must be odd, got " + std::to_string(options.kernel));
  const int64_t k = options.kernel, fan_in = options.in_channels * k * k,
                fan_out = options.out_channels * k * k;
  Tensor<T> w(Shape{options.out_channels, options.in_channels, k, k});
  Tensor<T> b(Shape{options.out_channels});
  switch (options.init) {
    case ConvInit::kPyTorchDefault: {
      const double bound = 1.0 / std::sqrt(static_cast<double>(fan_in));
      std::uniform_real_distribution<double> u(-bound, bound);
      for (int64_t i = 0; i < w.numel(); ++i) w[i] = static_cast<T>(u(*rng));
      for (int64_t i = 0; i < b.numel(); ++i) b[i] = static_cast<T>(u(*rng));
      break;
    }
    case ConvInit::kZero:
      break;
    case ConvInit::kKaimingNormalFanOut: {
      std::normal_distribution<double> n(0.0, std::sqrt(2.0 / static_cast<double>(fan_out)));
      for (int64_t i = 0; i < w.numel(); ++i) w[i] = static_cast<T>(n(*rng));
      break;
    }
  }
  this->AddParameter("weight", std::move(w));
  if (options.bias) this->AddParameter("bias", std::move(b));
}

template <typename T>
template <typename X>
X Conv2dLayer<T>::Apply(const X& x, const ParamList<X>& p) const {
  return options_.bias ? Conv2d(x, p[0], p[1]) : Conv2d(x, p[0]);
}

FLOWCLAS_INSTANTIATE_LAYER(Conv2dLayer)

}  // namespace flowclas
