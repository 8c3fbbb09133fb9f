#ifndef FLOWCLAS_GRAPH_OPS_NORMALIZE_H_
#define FLOWCLAS_GRAPH_OPS_NORMALIZE_H_

// L2 normalisation along one axis, as torch.nn.functional.normalize(x, p=2, dim=axis, eps):
//
//   y = x / d,   d = max(||x||_2, eps),  the norm taken along `axis` for each other index
//   g_x = (g - y * sum_k g_k y_k) / d    where ||x||_2 > eps
//   g_x = g / d                          where the norm is clamped (d = eps is a constant)
//
// FlowCLAS' projection head normalises each pixel's embedding over the channels (axis 1 of NCHW,
// or the columns of an N x C matrix). The output has x's shape; the backward saves y and 1/d.

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> L2Normalize(const Tensor<S>& x, int axis = 1, double eps = 1e-12);
template <typename T>
Var<T> L2Normalize(const Var<T>& x, int axis = 1, double eps = 1e-12);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_NORMALIZE_H_
