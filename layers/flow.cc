#include "layers/flow.h"

#include "graph/ops/elementwise.h"
#include "layers/actnorm.h"
#include "layers/permutation.h"

namespace flowclas {

template <typename T>
Flow<T>::Flow(const FlowOptions& options) {
  std::mt19937_64 rng(options.seed);
  const SubnetFactory<T> subnet = MakeSubnetFactory<T>(options.subnet, &rng);
  for (int l = 0; l < options.blocks; ++l) {
    const std::string block = std::to_string(l);
    layers_.push_back(this->AddChild(block + ".actnorm", std::make_unique<Actnorm<T>>(options.channels)));
    layers_.push_back(this->AddChild(
        block + ".permute", std::make_unique<Permutation<T>>(options.channels, options.seed + l)));
    layers_.push_back(this->AddChild(
        block + ".coupling",
        std::make_unique<AffineCoupling<T>>(options.channels, subnet, l, options.coupling)));
  }
}

template <typename T>
Flow<T>::Flow(std::vector<std::unique_ptr<FlowLayer<T>>> layers) {
  for (size_t i = 0; i < layers.size(); ++i)
    layers_.push_back(this->AddChild(std::to_string(i), std::move(layers[i])));
}

template <typename T>
void Flow<T>::InitializeFromData(const Tensor<T>& x) {
  NoGradScope no_grad;
  Tensor<T> h = x;
  for (size_t i = 0; i < layers_.size(); ++i) {
    layers_[i]->InitializeFromData(h);
    if (i + 1 < layers_.size()) h = layers_[i]->Forward(h).y;
  }
}

template <typename T>
template <typename X>
FlowResult<X> Flow<T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  FlowResult<X> r{x, X()};
  for (size_t i = 0; i < layers_.size(); ++i) {
    FlowResult<X> step = layers_[i]->Forward(r.y, this->ChildParams(p, i));
    r.y = step.y;
    r.logdet = i == 0 ? step.logdet : Add(r.logdet, step.logdet);
  }
  return r;
}

template <typename T>
template <typename X>
FlowResult<X> Flow<T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  FlowResult<X> r{y, X()};
  for (size_t k = layers_.size(); k-- > 0;) {
    FlowResult<X> step = layers_[k]->Inverse(r.y, this->ChildParams(p, k));
    r.y = step.y;
    r.logdet = k + 1 == layers_.size() ? step.logdet : Add(r.logdet, step.logdet);
  }
  return r;
}

FLOWCLAS_INSTANTIATE_FLOW_LAYER(Flow)

}  // namespace flowclas
