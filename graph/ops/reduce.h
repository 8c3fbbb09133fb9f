#ifndef FLOWCLAS_GRAPH_OPS_REDUCE_H_
#define FLOWCLAS_GRAPH_OPS_REDUCE_H_

// Reductions: sums and means over chosen axes or over everything, and a stable log-sum-exp.
//
//   Sum(x)                      y = sum_i x_i                      shape []      g_x = g
//   (broadcast) Mean(x)                     y = sum_i x_i / n                  shape []      g_x =
//   g / n Sum(x, axes, keepdim)       sums over `axes`                   see below     g_x =
//   expand(g) Mean(x, axes, keepdim)      sum over `axes` / (their product)  see below     g_x =
//   expand(g) / n LogSumExp(x, axis, keepdim) y = m + log sum_k exp(x_k - m),    m = max_k x_k
//                                                                                g_x = g exp(x - y)
//
// `axes` may be negative (-1 is the last) and in any order, each at most once. The reduced
// dimensions become 1 with keepdim (x [B, C, H, W], axes {0, 2, 3} -> [1, C, 1, 1], ready to
// broadcast against x) and disappear without it (-> [C]); reducing every axis without keepdim
// gives a scalar, shape []. expand(g) copies g back along the reduced dimensions.
//
// Subtracting the max keeps LogSumExp finite for any finite input (exp never sees a positive
// argument); a slice whose max is infinite is not shifted, so all -inf gives -inf as in PyTorch.
// Float sums accumulate in double (graph/ops/axis_util.h).
//
// Each op exists on Tensor<S> (the kernel, any scalar including jets) and on Var<T> (taped).

#include <vector>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> Sum(const Tensor<S>& x);
template <typename S>
Tensor<S> Mean(const Tensor<S>& x);
template <typename S>
Tensor<S> Sum(const Tensor<S>& x, const std::vector<int>& axes, bool keepdim = false);
template <typename S>
Tensor<S> Mean(const Tensor<S>& x, const std::vector<int>& axes, bool keepdim = false);
template <typename S>
Tensor<S> LogSumExp(const Tensor<S>& x, int axis, bool keepdim = false);

template <typename T>
Var<T> Sum(const Var<T>& x);
template <typename T>
Var<T> Mean(const Var<T>& x);
template <typename T>
Var<T> Sum(const Var<T>& x, const std::vector<int>& axes, bool keepdim = false);
template <typename T>
Var<T> Mean(const Var<T>& x, const std::vector<int>& axes, bool keepdim = false);
template <typename T>
Var<T> LogSumExp(const Var<T>& x, int axis, bool keepdim = false);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_REDUCE_H_
