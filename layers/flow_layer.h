#ifndef FLOWCLAS_LAYERS_FLOW_LAYER_H_
#define FLOWCLAS_LAYERS_FLOW_LAYER_H_

// FlowLayer<T>: the extension point. An invertible map of B x C x H x W feature maps with a
// per-pixel log-determinant.
//
//   Forward(x) -> {y, logdet}     logdet[b, 0, h, w] = the pixel's share of log|det dy/dx|
//   Inverse(y) -> {x, logdet}     logdet = exactly the negative of Forward's at that x
//
// Summing logdet over the pixels of image b gives log|det J_b| for that image (for layers whose
// Jacobian couples pixels, such as a coupling with a GroupNorm subnet, the map is the natural
// split of an exact total: the flow contract test checks the total against the full Jacobian).
//
// A new flow layer derives from FlowLayerBase<Derived, T> and writes
//   template <typename X> FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
//   template <typename X> FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;
// plus Name(); then it adds one line to tests/layers/flow_contract_test.cc. See
// layers/actnorm.h for a small example and layers/affine_coupling.h for a coupling.

#include <vector>

#include "layers/module.h"

namespace flowclas {

template <typename X>
struct FlowResult {
  X y;
  X logdet;  // B x 1 x H x W
};

// A zero log-det map (B x 1 x H x W, no gradient) for x's batch and spatial size: the log-det of a
// volume-preserving layer, and the map a per-channel constant log-det is broadcast onto.
template <typename X>
X ZeroLogdetMap(const X& x) {
  const Tensor<typename ScalarOf<X>::type> zeros(Shape{x.shape()[0], 1, x.shape()[2], x.shape()[3]});
  if constexpr (IsVar<X>::value) {
    return X(zeros);
  } else {
    return zeros;
  }
}

template <typename T>
class FlowLayer : public Module<T> {
 public:
#define FLOWCLAS_FLOW_LAYER_VIRTUALS(X)                                               \
  virtual FlowResult<X> Forward(const X& x, const ParamList<X>& p) const = 0;         \
  virtual FlowResult<X> Inverse(const X& y, const ParamList<X>& p) const = 0;
  FLOWCLAS_FOR_EACH_VALUE_KIND(FLOWCLAS_FLOW_LAYER_VIRTUALS, T)
#undef FLOWCLAS_FLOW_LAYER_VIRTUALS

  // Channels out for channels in (every layer here keeps the shape).
  virtual Shape OutputShape(const Shape& in) const { return in; }

  // Data-dependent initialisation from a batch of this layer's inputs (Actnorm); a no-op for
  // layers without one. Called once, before training, by Flow::InitializeFromData.
  virtual void InitializeFromData(const Tensor<T>& x) {}

  // With the layer's own parameters.
  template <typename X>
  FlowResult<X> Forward(const X& x) const {
    const std::vector<X> p = ParamsAs<X>(this->Parameters());
    return Forward(x, ParamList<X>(p));
  }
  template <typename X>
  FlowResult<X> Inverse(const X& y) const {
    const std::vector<X> p = ParamsAs<X>(this->Parameters());
    return Inverse(y, ParamList<X>(p));
  }
};

template <typename Derived, typename T>
class FlowLayerBase : public FlowLayer<T> {
 public:
  using FlowLayer<T>::Forward;
  using FlowLayer<T>::Inverse;
#define FLOWCLAS_FLOW_LAYER_FORWARDS(X)                                                     \
  FlowResult<X> Forward(const X& x, const ParamList<X>& p) const final {                    \
    return Self().ApplyForward(x, p);                                                       \
  }                                                                                         \
  FlowResult<X> Inverse(const X& y, const ParamList<X>& p) const final {                    \
    return Self().ApplyInverse(y, p);                                                       \
  }
  FLOWCLAS_FOR_EACH_VALUE_KIND(FLOWCLAS_FLOW_LAYER_FORWARDS, T)
#undef FLOWCLAS_FLOW_LAYER_FORWARDS

 private:
  const Derived& Self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace flowclas

// In a flow layer's .cc, after the member definitions: instantiates the layer, its FlowLayerBase
// and its ApplyForward / ApplyInverse for float and double and every kind of value.
#define FLOWCLAS_INSTANTIATE_FLOW_APPLY(Layer, X)                                                  \
  template ::flowclas::FlowResult<X> Layer::ApplyForward<X>(const X&, const ::flowclas::ParamList<X>&) \
      const;                                                                                       \
  template ::flowclas::FlowResult<X> Layer::ApplyInverse<X>(const X&, const ::flowclas::ParamList<X>&) \
      const;
#define FLOWCLAS_INSTANTIATE_FLOW_LAYER_FOR(Class, T)          \
  template class ::flowclas::FlowLayerBase<Class<T>, T>;      \
  template class Class<T>;                                     \
  FLOWCLAS_FOR_EACH_VALUE_KIND_WITH(FLOWCLAS_INSTANTIATE_FLOW_APPLY, Class<T>, T)
#define FLOWCLAS_INSTANTIATE_FLOW_LAYER(Class)      \
  FLOWCLAS_INSTANTIATE_FLOW_LAYER_FOR(Class, float) \
  FLOWCLAS_INSTANTIATE_FLOW_LAYER_FOR(Class, double)

#endif  // FLOWCLAS_LAYERS_FLOW_LAYER_H_
