#ifndef FLOWCLAS_LAYERS_LAYER_H_
#define FLOWCLAS_LAYERS_LAYER_H_

// Layer<T>: a module mapping one value to another (conv, subnet, heads).
//
// The four Forward overloads are the four kinds of value of layers/generic.h. A concrete layer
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
  virtual Var<T> Forward(const Var<T>& x, const ParamList<Var<T>>& p) const = 0;
  virtual Tensor<T> Forward(const Tensor<T>& x, const ParamList<Tensor<T>>& p) const = 0;
  virtual Tensor<JetD1> Forward(const Tensor<JetD1>& x, const ParamList<Tensor<JetD1>>& p) const = 0;
  virtual Tensor<JetD8> Forward(const Tensor<JetD8>& x, const ParamList<Tensor<JetD8>>& p) const = 0;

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
  Var<T> Forward(const Var<T>& x, const ParamList<Var<T>>& p) const final { return Self().Apply(x, p); }
  Tensor<T> Forward(const Tensor<T>& x, const ParamList<Tensor<T>>& p) const final {
    return Self().Apply(x, p);
  }
  Tensor<JetD1> Forward(const Tensor<JetD1>& x, const ParamList<Tensor<JetD1>>& p) const final {
    return Self().Apply(x, p);
  }
  Tensor<JetD8> Forward(const Tensor<JetD8>& x, const ParamList<Tensor<JetD8>>& p) const final {
    return Self().Apply(x, p);
  }

 private:
  const Derived& Self() const { return static_cast<const Derived&>(*this); }
};

}  // namespace flowclas

// In a layer's .cc, after the member definitions: instantiates the layer, its LayerBase and its
// member template Apply for float and double and all four kinds of value, so that callers holding
// the concrete type (whose final Forwards inline into Apply) link.
#define FLOWCLAS_INSTANTIATE_LAYER_APPLY(Class, T, X) \
  template X Class<T>::Apply<X>(const X&, const ::flowclas::ParamList<X>&) const;
#define FLOWCLAS_INSTANTIATE_LAYER_FOR(Class, T)                                 \
  template class ::flowclas::LayerBase<Class<T>, T>;                            \
  template class Class<T>;                                                       \
  FLOWCLAS_INSTANTIATE_LAYER_APPLY(Class, T, ::flowclas::Var<T>)                 \
  FLOWCLAS_INSTANTIATE_LAYER_APPLY(Class, T, ::flowclas::Tensor<T>)              \
  FLOWCLAS_INSTANTIATE_LAYER_APPLY(Class, T, ::flowclas::Tensor<::flowclas::JetD1>) \
  FLOWCLAS_INSTANTIATE_LAYER_APPLY(Class, T, ::flowclas::Tensor<::flowclas::JetD8>)
#define FLOWCLAS_INSTANTIATE_LAYER(Class)  \
  FLOWCLAS_INSTANTIATE_LAYER_FOR(Class, float) \
  FLOWCLAS_INSTANTIATE_LAYER_FOR(Class, double)

#endif  // FLOWCLAS_LAYERS_LAYER_H_
