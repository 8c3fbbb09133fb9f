#ifndef FLOWCLAS_GRAPH_OPS_BROADCAST_H_
#define FLOWCLAS_GRAPH_OPS_BROADCAST_H_

// NumPy broadcasting for element-wise ops, and its adjoint.
//
//   BroadcastBinary(a, b, f, "Add")   out[i] = f(a[i'], b[i''])  with out.shape = broadcast(a, b)
//   SumToShape(g, shape)              sums g over the dimensions a broadcast stretched to `shape`
//
// SumToShape is the backward of broadcasting: if y = f(a, b) broadcasts a from shape [1, C, 1, 1]
// to [B, C, H, W], then g_a = SumToShape(g_y * df/da, [1, C, 1, 1]).
//
// Both run on the thread pool (graph/parallel.h) for large tensors; SumToShape adds its terms in
// the same order for any thread count (ForEachReducedRow), so its result never depends on it.

#include <array>

#include "graph/ops/lane_sum.h"
#include "graph/parallel.h"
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

// Row r of the 4-D dims `d`, rows running along the last dimension: its three outer indices.
inline std::array<int64_t, 3> RowIndices(const std::array<int64_t, 4>& d, int64_t r) {
  return {r / (d[1] * d[2]), r / d[2] % d[1], r % d[2]};
}

// Calls row(i0, i1, i2) for every row of the 4-D dims `d`, for a reduction that adds each row into
// an output with strides `st` (BroadcastStrides4 of the reduced shape). The rows are shared out
// along the outermost dimension the output keeps, so each output entry belongs to one thread and
// receives its terms in the serial row-major order: sums are bit-identical for any thread count.
// An output that keeps none of the three outer dimensions (rows all summed together) is serial.
template <typename F>
void ForEachReducedRow(const std::array<int64_t, 4>& d, const std::array<int64_t, 4>& st,
                       const F& row) {
  int split = 0;
  while (split < 3 && st[split] == 0) ++split;
  // The rows whose index along `split` lies in [begin, end); every row when nothing is split.
  auto rows = [&](int64_t begin, int64_t end) {
    std::array<int64_t, 3> lo{0, 0, 0}, hi{d[0], d[1], d[2]};
    if (split < 3) lo[split] = begin, hi[split] = end;
    for (int64_t i0 = lo[0]; i0 < hi[0]; ++i0)
      for (int64_t i1 = lo[1]; i1 < hi[1]; ++i1)
        for (int64_t i2 = lo[2]; i2 < hi[2]; ++i2) row(i0, i1, i2);
  };
  if (split == 3) {
    rows(0, 0);
    return;
  }
  int64_t slab = d[3];  // entries per index of `split`
  for (int i = 0; i < 3; ++i)
    if (i != split) slab *= d[i];
  ParallelFor(d[split], rows, MinChunkRows(slab));
}

template <typename S, typename F>
Tensor<S> BroadcastBinary(const Tensor<S>& a, const Tensor<S>& b, F f, const char* op) {
  if (a.shape() == b.shape()) {  // the common case: no index arithmetic
    auto out = Tensor<S>::Uninitialized(a.shape());
    const S* pa = a.data();
    const S* pb = b.data();
    S* po = out.data();
    ParallelFor(
        out.numel(),
        [&](int64_t begin, int64_t end) {
          for (int64_t i = begin; i < end; ++i) po[i] = f(pa[i], pb[i]);
        },
        kMinParallelEntries);
    return out;
  }
  const Shape shape = BroadcastShapes(a.shape(), b.shape(), op);
  auto out = Tensor<S>::Uninitialized(shape);
  const std::array<int64_t, 4> d = Dims4(shape), sa = BroadcastStrides4(a.shape()),
                               sb = BroadcastStrides4(b.shape());
  S* po = out.data();
  ParallelFor(
      d[0] * d[1] * d[2],
      [&](int64_t begin, int64_t end) {
        for (int64_t r = begin; r < end; ++r) {
          const std::array<int64_t, 3> i = RowIndices(d, r);
          const S* pa = a.data() + i[0] * sa[0] + i[1] * sa[1] + i[2] * sa[2];
          const S* pb = b.data() + i[0] * sb[0] + i[1] * sb[1] + i[2] * sb[2];
          S* row = po + r * d[3];
          for (int64_t i3 = 0; i3 < d[3]; ++i3) row[i3] = f(pa[i3 * sa[3]], pb[i3 * sb[3]]);
        }
      },
      MinChunkRows(d[3]));
  return out;
}

template <typename S>
Tensor<S> SumToShape(const Tensor<S>& g, const Shape& target) {
  if (g.shape() == target) return g;
  Tensor<S> out(target);
  const std::array<int64_t, 4> d = Dims4(g.shape()), st = BroadcastStrides4(target);
  const S* pg = g.data();
  S* po = out.data();
  const int64_t n = d[3];
  ForEachReducedRow(d, st, [&](int64_t i0, int64_t i1, int64_t i2) {
    const S* row = pg + ((i0 * d[1] + i1) * d[2] + i2) * n;
    S* o = po + i0 * st[0] + i1 * st[1] + i2 * st[2];
    if (st[3] == 0) {  // the row folds into one output (graph/ops/lane_sum.h)
      *o += LaneSum<S>(n, [row](int64_t i3) { return row[i3]; });
    } else {  // a kept last dimension has stride 1: out and g rows side by side
      for (int64_t i3 = 0; i3 < n; ++i3) o[i3] += row[i3];
    }
  });
  return out;
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_BROADCAST_H_
