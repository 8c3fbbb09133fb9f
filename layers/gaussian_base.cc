#include "layers/gaussian_base.h"

#include <cmath>

#include "graph/ops/elementwise.h"
#include "graph/ops/gaussian.h"

namespace flowclas {

namespace {
const double kHalfLog2Pi = 0.5 * std::log(2 * M_PI);
}  // namespace

template <typename T>
GaussianBase<T>::GaussianBase(int64_t channels) {
  this->AddParameter("mu", Tensor<T>(Shape{1, channels, 1, 1}));
  this->AddParameter("log_sigma", Tensor<T>(Shape{1, channels, 1, 1}));
}

template <typename T>
template <typename X>
X GaussianBase<T>::Apply(const X& z, const ParamList<X>& p) const {
  const double channels = static_cast<double>(z.shape()[1]);
  return AddScalar(GaussianLogDensity(z, p[0], p[1]), -kHalfLog2Pi * channels);
}

template <typename T>
template <typename X>
X GaussianBase<T>::MeanLogDensity(const X& z, const ParamList<X>& p, bool with_constant) const {
  const X mean =
      MulScalar(GaussianLogDensity(z, p[0], p[1]), 1.0 / static_cast<double>(z.shape()[1]));
  return with_constant ? AddScalar(mean, -kHalfLog2Pi) : mean;
}

template <typename T>
Tensor<T> GaussianBase<T>::MeanLogDensity(const Tensor<T>& z, bool with_constant) const {
  const std::vector<Tensor<T>> p = ParamsAs<Tensor<T>>(this->Parameters());
  return MeanLogDensity(z, ParamList<Tensor<T>>(p), with_constant);
}

FLOWCLAS_INSTANTIATE_LAYER(GaussianBase)
template Var<float> GaussianBase<float>::MeanLogDensity(const Var<float>&, const ParamList<Var<float>>&, bool) const;
template Var<double> GaussianBase<double>::MeanLogDensity(const Var<double>&, const ParamList<Var<double>>&, bool) const;

}  // namespace flowclas
