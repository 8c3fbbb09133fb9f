#ifndef FLOWCLAS_LAYERS_GENERIC_H_
#define FLOWCLAS_LAYERS_GENERIC_H_

// Layers are written once, generically, over the kind of value they compute with:
//
//   X = Var<T>          training: the tape records every op (T = float; double in tests)
//   X = Tensor<T>       plain values (central differences in the gradient checks)
//   X = Tensor<JetD1>   one forward-mode direction (the adjoint test)
//   X = Tensor<JetD8>   eight Jacobian columns per pass (the flow's exact log|det J| test)
//
// Every graph op exists for all four with one name, so a layer's body
//   template <typename X> X Apply(const X& x, const ParamList<X>& p) const
// is just ops. Its parameters arrive as a ParamList<X>: the module's own parameters in registration
// order, then each child's, so a test can substitute any values (and differentiate them).

#include <cstddef>
#include <type_traits>
#include <vector>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

// A read-only view of consecutive parameter values.
template <typename X>
class ParamList {
 public:
  ParamList() = default;
  explicit ParamList(const std::vector<X>& values) : data_(values.data()), size_(values.size()) {}
  ParamList(const X* data, size_t size) : data_(data), size_(size) {}

  const X& operator[](size_t i) const { return data_[i]; }
  size_t size() const { return size_; }
  ParamList Sub(size_t offset, size_t n) const { return ParamList(data_ + offset, n); }

 private:
  const X* data_ = nullptr;
  size_t size_ = 0;
};

template <typename X>
struct IsVar : std::false_type {};
template <typename T>
struct IsVar<Var<T>> : std::true_type {};

// The scalar type inside X: T for Var<T>, S for Tensor<S>.
template <typename X>
struct ScalarOf {
  using type = typename X::Scalar;
};
template <typename T>
struct ScalarOf<Var<T>> {
  using type = T;
};

// A value of kind X that carries no gradient, from a plain tensor.
template <typename X, typename T>
X Constant(const Tensor<T>& t) {
  // The same scalar type shares the storage: ops never write into their inputs (graph/tensor.h).
  if constexpr (std::is_same_v<X, Var<T>>) {
    return X(t);
  } else if constexpr (IsVar<X>::value) {
    return X(Cast<typename ScalarOf<X>::type>(t));
  } else if constexpr (std::is_same_v<X, Tensor<T>>) {
    return t;
  } else {
    using S = typename X::Scalar;
    Tensor<S> out(t.shape());
    for (int64_t i = 0; i < t.numel(); ++i) out[i] = S(static_cast<double>(t[i]));
    return out;
  }
}

// The plain values of X (the real parts of jets), e.g. for data-dependent decisions.
template <typename X>
const auto& ValueOf(const X& x) {
  if constexpr (IsVar<X>::value) {
    return x.value();
  } else {
    return x;
  }
}

// Parameters as X: the Vars themselves when taping, their values converted otherwise.
template <typename X, typename T>
std::vector<X> ParamsAs(const std::vector<Var<T>>& params) {
  if constexpr (std::is_same_v<X, Var<T>>) {
    return params;
  } else {
    std::vector<X> out;
    out.reserve(params.size());
    for (const auto& p : params) out.push_back(Constant<X>(p.value()));
    return out;
  }
}

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_GENERIC_H_
