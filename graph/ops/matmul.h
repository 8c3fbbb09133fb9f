#ifndef FLOWCLAS_GRAPH_OPS_MATMUL_H_
#define FLOWCLAS_GRAPH_OPS_MATMUL_H_

// Matrix product of two 2-D tensors, either operand optionally transposed.
//
//   MatMul(a, b, ta, tb) = op(a) op(b)        op(a): M x K, op(b): K x N, result M x N
//                                             op(x) = x^T when its flag is set, else x
//   g_op(a) = g op(b)^T    so  g_a = g op(b)^T  (ta = false)   or  g_a = op(b) g^T  (ta = true)
//   g_op(b) = op(a)^T g    so  g_b = op(a)^T g  (tb = false)   or  g_b = g^T op(a)  (tb = true)
//
// The transposes are never materialised: they are flags of the underlying Gemm (graph/ops/gemm.h),
// e.g. InfoNCE's similarity matrix anchors @ contrast^T is MatMul(anchors, contrast, false, true).
// Large products are split over the ParallelFor threads by blocks of rows of the result.
// As every op: a bare kernel on Tensor<S> (any scalar, jets included) and a taped op on Var<T>.

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> MatMul(const Tensor<S>& a, const Tensor<S>& b, bool transpose_a = false,
                 bool transpose_b = false);
template <typename T>
Var<T> MatMul(const Var<T>& a, const Var<T>& b, bool transpose_a = false, bool transpose_b = false);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_MATMUL_H_
