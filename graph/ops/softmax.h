#ifndef FLOWCLAS_GRAPH_OPS_SOFTMAX_H_
#define FLOWCLAS_GRAPH_OPS_SOFTMAX_H_

// Softmax and log-softmax along one axis (default 1: the channels of NCHW, the columns of an
// N x C matrix), stable for any finite logits: the max is subtracted first and the log of the sum
// is kept apart from it (MaxAndLogSum in graph/ops/axis_util.h).
//
//   Softmax(x, axis)     y_k = exp(x_k - lse),  lse = log sum_j exp(x_j)
//                        g_x = y * (g - sum_k g_k y_k)
//   LogSoftmax(x, axis)  y_k = x_k - lse
//                        g_x = g - exp(y) * sum_k g_k
//
// The sums run along `axis` only; every other index is an independent slice. The output has x's
// shape, and the backward saves only the output y.

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> Softmax(const Tensor<S>& x, int axis = 1);
template <typename S>
Tensor<S> LogSoftmax(const Tensor<S>& x, int axis = 1);

template <typename T>
Var<T> Softmax(const Var<T>& x, int axis = 1);
template <typename T>
Var<T> LogSoftmax(const Var<T>& x, int axis = 1);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_SOFTMAX_H_
