#ifndef FLOWCLAS_GRAPH_OPS_ELEMENTWISE_H_
#define FLOWCLAS_GRAPH_OPS_ELEMENTWISE_H_

// Element-wise arithmetic with NumPy broadcasting over size-1 dimensions (graph/ops/broadcast.h).
//
//   Add(a, b) = a + b      g_a = sum_bcast(g),        g_b = sum_bcast(g)
//   Sub(a, b) = a - b      g_a = sum_bcast(g),        g_b = -sum_bcast(g)
//   Mul(a, b) = a * b      g_a = sum_bcast(g * b),    g_b = sum_bcast(g * a)
//   Div(a, b) = a / b      g_a = sum_bcast(g / b),    g_b = -sum_bcast(g * a / b^2)
//   AddScalar(x, c) = x + c        g_x = g
//   MulScalar(x, c) = c * x        g_x = c g
//
// sum_bcast sums over the dimensions the operand was stretched along. Every op exists twice with
// one name: on Var<T> (taped, T = float or double) and on Tensor<S> (the bare kernel, any scalar
// including jets) — so a test can run the very same expression through both.

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S> Tensor<S> Add(const Tensor<S>& a, const Tensor<S>& b);
template <typename S> Tensor<S> Sub(const Tensor<S>& a, const Tensor<S>& b);
template <typename S> Tensor<S> Mul(const Tensor<S>& a, const Tensor<S>& b);
template <typename S> Tensor<S> Div(const Tensor<S>& a, const Tensor<S>& b);
template <typename S> Tensor<S> AddScalar(const Tensor<S>& x, double c);
template <typename S> Tensor<S> MulScalar(const Tensor<S>& x, double c);

template <typename T> Var<T> Add(const Var<T>& a, const Var<T>& b);
template <typename T> Var<T> Sub(const Var<T>& a, const Var<T>& b);
template <typename T> Var<T> Mul(const Var<T>& a, const Var<T>& b);
template <typename T> Var<T> Div(const Var<T>& a, const Var<T>& b);
template <typename T> Var<T> AddScalar(const Var<T>& x, double c);
template <typename T> Var<T> MulScalar(const Var<T>& x, double c);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_ELEMENTWISE_H_
