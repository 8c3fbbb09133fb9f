#ifndef FLOWCLAS_GRAPH_OPS_CHANNELS_H_
#define FLOWCLAS_GRAPH_OPS_CHANNELS_H_

// Slicing, concatenating and gathering along one axis: the affine coupling's split of x into
// x1 = x[:, :C1] and x2 = x[:, C1:] and its merge, the flow's fixed channel permutation, and the
// batch split of the mix and outlier images that run through the flow together.
//
// View the input as [outer, n, inner] around `axis` (for NCHW and axis 1: [N, C, H*W]).
//
//   Slice(x, axis, b, e)   y[o, k, i] = x[o, b + k, i]  for k < e - b
//                          g_x = g placed at b:e along the axis, 0 elsewhere
//   Concat({x_1..x_m}, a)  y = x_1, ..., x_m stacked along a
//                          g_x_j = the j-th block of g along a
//   Gather(x, axis, idx)   y[o, k, i] = x[o, idx[k], i]  for k < idx.size()
//                          g_x[o, idx[k], i] += g[o, k, i]
//
// Gather takes any index list (a permutation, a selection, repeats); repeated indices add up in
// the gradient. Named forms for the two axes FlowCLAS uses:
//
//   SliceChannels(x, b, e) = Slice(x, 1, b, e)     SliceBatch(x, b, e) = Slice(x, 0, b, e)
//   ConcatChannels(xs)     = Concat(xs, 1)         ConcatBatch(xs)     = Concat(xs, 0)
//   GatherChannels(x, idx) = Gather(x, 1, idx)     (y[:, c] = x[:, idx[c]])
//
// Every op exists for Var<T> (taped, T = float or double) and Tensor<S> (the bare kernel, any
// scalar including jets); the kernels also take Tensor<uint8_t> label maps. Concat also takes a
// braced list: ConcatChannels({x1, x2}). Shape errors (axis out of range, begin/end outside the
// axis, inputs that differ off the axis, an index out of range) are thrown when the op is built.

#include <cstdint>
#include <initializer_list>
#include <vector>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> Slice(const Tensor<S>& x, int axis, int64_t begin, int64_t end);
template <typename S>
Tensor<S> Concat(const std::vector<Tensor<S>>& xs, int axis);
template <typename S>
Tensor<S> Gather(const Tensor<S>& x, int axis, const std::vector<int64_t>& index);

template <typename T>
Var<T> Slice(const Var<T>& x, int axis, int64_t begin, int64_t end);
template <typename T>
Var<T> Concat(const std::vector<Var<T>>& xs, int axis);
template <typename T>
Var<T> Gather(const Var<T>& x, int axis, const std::vector<int64_t>& index);

// Braced lists: Concat({a, b}, 1).
template <typename S>
Tensor<S> Concat(std::initializer_list<Tensor<S>> xs, int axis) {
  return Concat(std::vector<Tensor<S>>(xs), axis);
}
template <typename T>
Var<T> Concat(std::initializer_list<Var<T>> xs, int axis) {
  return Concat(std::vector<Var<T>>(xs), axis);
}

// Named forms (X is Var<T> or Tensor<S>).
template <typename X>
X SliceChannels(const X& x, int64_t begin, int64_t end) {
  return Slice(x, 1, begin, end);
}
template <typename X>
X SliceBatch(const X& x, int64_t begin, int64_t end) {
  return Slice(x, 0, begin, end);
}
template <typename X>
X GatherChannels(const X& x, const std::vector<int64_t>& index) {
  return Gather(x, 1, index);
}
template <typename X>
X ConcatChannels(const std::vector<X>& xs) {
  return Concat(xs, 1);
}
template <typename X>
X ConcatChannels(std::initializer_list<X> xs) {
  return Concat(std::vector<X>(xs), 1);
}
template <typename X>
X ConcatBatch(const std::vector<X>& xs) {
  return Concat(xs, 0);
}
template <typename X>
X ConcatBatch(std::initializer_list<X> xs) {
  return Concat(std::vector<X>(xs), 0);
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_CHANNELS_H_
