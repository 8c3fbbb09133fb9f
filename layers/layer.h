#ifndef FLOWCLAS_LAYERS_LAYER_H_
#define FLOWCLAS_LAYERS_LAYER_H_

// Layer<T>: a module mapping one value to another (conv, subnet, heads).
//
// The Forward overloads are the kinds of value of graph/value_kinds.h, one per kind. A concrete layer
// does not write them: it derives from LayerBase<Derived, T> and writes one
//   template <typename X> X Apply(const X& x, const ParamList<X>& p) const;
// and LayerBase forwards every overload to it.
//
//   Var<float> y = layer(x);                     // with the layer's own parameters, taped
//   Tensor<JetD8> yj = layer.Forward(xj, pj);    // with substituted parameter values

#include <vector>

#include "layers/module.h"

namespace flowclas {

template <typename T>
class Layer : public Module<T> {
 public:
#define FLOWCLAS_LAYER_VIRTUAL(X) virtual X Forward(const X& x, const ParamList<X>& p) const = 0;
  FLOWCLAS_FOR_EACH_VALUE_KIND(FLOWCLAS_LAYER_VIRTUAL, T)
#undef FLOWCLAS_LAYER_VIRTUAL

  // With the layer's own parameters.
  template <typename X>
  X operator()(const X& x) const {
    const std::vector<X> p = ParamsAs<X>(this->Parameters());
    return Forward(x, ParamList<X>(p));
  }
};

template <typename Derived, typename T>
class LayerBase : public Layer<T> {
 public:
#define FLOWCLAS_LAYER_FORWARD(X) \
  X Forward(const X& x, const ParamList<X>& p) const final { return Self().Apply(x, p); }
  FLOWCLAS_FOR_EACH_VALUE_KIND(FLOWCLAS_LAYER_FORWARD, T)
#undef FLOWCLAS_LAYER_FORWARD

 private:
  const Derived& Self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace flowclas

// In a layer's .cc, after the member definitions: instantiates the layer, its LayerBase and its
// member template Apply for float and double and every kind of value, so that callers holding
// the concrete type (whose final Forwards inline into Apply) link.
#define FLOWCLAS_INSTANTIATE_LAYER_APPLY(Layer, X) \
  template X Layer::Apply<X>(const X&, const ::flowclas::ParamList<X>&) const;
#define FLOWCLAS_INSTANTIATE_LAYER_FOR(Class, T)      \
  template class ::flowclas::LayerBase<Class<T>, T>; \
  template class Class<T>;                            \
  FLOWCLAS_FOR_EACH_VALUE_KIND_WITH(FLOWCLAS_INSTANTIATE_LAYER_APPLY, Class<T>, T)
#define FLOWCLAS_INSTANTIATE_LAYER(Class)  \
  FLOWCLAS_INSTANTIATE_LAYER_FOR(Class, float) \
  FLOWCLAS_INSTANTIATE_LAYER_FOR(Class, double)

#endif  // FLOWCLAS_LAYERS_LAYER_H_
