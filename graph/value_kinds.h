#ifndef FLOWCLAS_GRAPH_VALUE_KINDS_H_
#define FLOWCLAS_GRAPH_VALUE_KINDS_H_

// The kinds of value that layers and losses are written over, once, generically:
//
//   X = Var<T>          training: the tape records every op (T = float; double in tests)
//   X = Tensor<T>       plain values (central differences in the gradient checks)
//   X = Tensor<JetD1>   one forward-mode direction (the adjoint test)
//   X = Tensor<JetD8>   eight Jacobian columns per pass (the flow's exact log|det J| test)
//
// Every graph op exists for all of them under one name, so a generic body is just ops. This
// header lists the kinds exactly once (FLOWCLAS_FOR_EACH_VALUE_KIND); every explicit
// instantiation and every set of virtual overloads in the project expands it:
//
//   FLOWCLAS_FOR_EACH_VALUE_KIND(M, float)  ->  M(Var<float>) M(Tensor<float>)
//                                               M(Tensor<JetD1>) M(Tensor<JetD8>)
//   FLOWCLAS_FOR_EACH_VALUE(M)              ->  the six distinct kinds over T = float and double
//
// and the few helpers a generic body needs to tell them apart.

#include <type_traits>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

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

}  // namespace flowclas

// The kinds, each named once: two over a real type T, and the two jet tensors (double only).
// M(A, X) is called with a context argument A that the callers below pass through.
#define FLOWCLAS_REAL_VALUES_(M, A, T) M(A, ::flowclas::Var<T>) M(A, ::flowclas::Tensor<T>)
#define FLOWCLAS_JET_VALUES_(M, A) \
  M(A, ::flowclas::Tensor<::flowclas::JetD1>) M(A, ::flowclas::Tensor<::flowclas::JetD8>)
#define FLOWCLAS_CALL_WITH_X_(M, X) M(X)

// M(A, X) for each kind a layer over the real type T computes with, e.g. with A = the layer class
// for its explicit instantiations (layers/layer.h).
#define FLOWCLAS_FOR_EACH_VALUE_KIND_WITH(M, A, T) FLOWCLAS_REAL_VALUES_(M, A, T) FLOWCLAS_JET_VALUES_(M, A)
// M(X) for the same kinds (a layer's virtual overloads).
#define FLOWCLAS_FOR_EACH_VALUE_KIND(M, T) FLOWCLAS_FOR_EACH_VALUE_KIND_WITH(FLOWCLAS_CALL_WITH_X_, M, T)
// M(X) for each distinct kind over float and double, the jet tensors once: what a free generic
// function (a loss) is instantiated for.
#define FLOWCLAS_FOR_EACH_VALUE(M)                                                            \
  FLOWCLAS_REAL_VALUES_(FLOWCLAS_CALL_WITH_X_, M, float)                                      \
  FLOWCLAS_REAL_VALUES_(FLOWCLAS_CALL_WITH_X_, M, double) FLOWCLAS_JET_VALUES_(FLOWCLAS_CALL_WITH_X_, M)

#endif  // FLOWCLAS_GRAPH_VALUE_KINDS_H_
