#ifndef FLOWCLAS_GRAPH_OPS_BROADCAST_H_
#define FLOWCLAS_GRAPH_OPS_BROADCAST_H_

// NumPy broadcasting for element-wise ops, and its adjoint.
//
//   BroadcastBinary(a, b, f, "Add")   out[i] = f(a[i'], b[i''])  with out.shape = broadcast(a, b)
//   SumToShape(g, shape)              sums g over the dimensions a broadcast stretched to `shape`
//
// SumToShape is the backward of broadcasting: if y = f(a, b) broadcasts a from shape [1, C, 1, 1]
// to [B, C, H, W], then g_a = SumToShape(g_y * df/da, [1, C, 1, 1]).

#include <array>

#include "graph/tensor.h"

namespace flowclas {

// The shape as four dimensions, padded with leading ones.
inline std::array<int64_t, 4> Dims4(const Shape& s) {
  std::array<int64_t, 4> d{1, 1, 1, 1};
  for (int i = 0; i < s.rank(); ++i) d[4 - s.rank() + i] = s[i];
  return d;
}

// Strides over `s` seen as four dimensions, 0 where the dimension is 1 (so it is broadcast).
inline std::array<int64_t, 4> BroadcastStrides4(const Shape& s) {
  const std::array<int64_t, 4> d = Dims4(s);
  std::array<int64_t, 4> st{};
  int64_t stride = 1;
  for (int i = 3; i >= 0; --i) {
    st[i] = d[i] == 1 ? 0 : stride;
    stride *= d[i];
  }
  return st;
}

template <typename S, typename F>
Tensor<S> BroadcastBinary(const Tensor<S>& a, const Tensor<S>& b, F f, const char* op) {
  if (a.shape() == b.shape()) {  // the common case: no index arithmetic
    Tensor<S> out(a.shape());
    const S* pa = a.data();
    const S* pb = b.data();
    S* po = out.data();
    for (int64_t i = 0, n = out.numel(); i < n; ++i) po[i] = f(pa[i], pb[i]);
    return out;
  }
  const Shape shape = BroadcastShapes(a.shape(), b.shape(), op);
  Tensor<S> out(shape);
  const std::array<int64_t, 4> d = Dims4(shape), sa = BroadcastStrides4(a.shape()),
                               sb = BroadcastStrides4(b.shape());
  S* po = out.data();
  for (int64_t i0 = 0; i0 < d[0]; ++i0)
    for (int64_t i1 = 0; i1 < d[1]; ++i1)
      for (int64_t i2 = 0; i2 < d[2]; ++i2) {
        const S* pa = a.data() + i0 * sa[0] + i1 * sa[1] + i2 * sa[2];
        const S* pb = b.data() + i0 * sb[0] + i1 * sb[1] + i2 * sb[2];
        for (int64_t i3 = 0; i3 < d[3]; ++i3) *po++ = f(pa[i3 * sa[3]], pb[i3 * sb[3]]);
      }
  return out;
}

template <typename S>
Tensor<S> SumToShape(const Tensor<S>& g, const Shape& target) {
  if (g.shape() == target) return g;
  Tensor<S> out(target);
  const std::array<int64_t, 4> d = Dims4(g.shape()), st = BroadcastStrides4(target);
  const S* pg = g.data();
  for (int64_t i0 = 0; i0 < d[0]; ++i0)
    for (int64_t i1 = 0; i1 < d[1]; ++i1)
      for (int64_t i2 = 0; i2 < d[2]; ++i2) {
        S* po = out.data() + i0 * st[0] + i1 * st[1] + i2 * st[2];
        for (int64_t i3 = 0; i3 < d[3]; ++i3) po[i3 * st[3]] += *pg++;
      }
  return out;
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_BROADCAST_H_
