#include "graph/ops/channels.h"

#include <algorithm>
#include <string>

#include "graph/ops/axis_util.h"
#include "graph/parallel.h"

namespace flowclas {

namespace {

Shape WithDim(const Shape& s, int axis, int64_t n) {
  Shape out = s;
  out[axis] = n;
  return out;
}

void CheckSliceRange(const Shape& s, int axis, int64_t begin, int64_t end) {
  if (begin < 0 || begin > end || end > s[axis])
    ThrowShapeError("Slice",
                    "range [" + std::to_string(begin) + ", " + std::to_string(end) +
                        ") is not inside axis " + std::to_string(axis),
                    s);
}

// The concatenated shape; throws unless every input matches the first off `axis`.
Shape ConcatShape(const std::vector<Shape>& shapes, int axis_in) {
  if (shapes.empty()) throw std::invalid_argument("Concat: no inputs");
  const Shape& s0 = shapes[0];
  const int axis = s0.Axis(axis_in, "Concat");
  int64_t n = 0;
  for (const Shape& s : shapes) {
    bool same = s.rank() == s0.rank();
    for (int i = 0; same && i < s.rank(); ++i) same = i == axis || s[i] == s0[i];
    if (!same) ThrowShapeError("Concat", "inputs differ off axis " + std::to_string(axis), s0, s);
    n += s[axis];
  }
  return WithDim(s0, axis, n);
}

void CheckGatherIndex(const Shape& s, int axis, const std::vector<int64_t>& index) {
  for (int64_t k : index)
    if (k < 0 || k >= s[axis])
      ThrowShapeError(
          "Gather", "index " + std::to_string(k) + " out of range on axis " + std::to_string(axis),
          s);
}

// Calls segment(r, lo, hi) over `rows` rows of `len` entries each, [lo, hi) a part of row r, the
// parts covering every row once. The entries (not just the rows) are shared out over the thread
// pool, so that one long row (a slice along the batch axis) is split as well. For rows that are
// written independently of each other.
template <typename F>
void ForEachRowSegment(int64_t rows, int64_t len, const F& segment) {
  ParallelFor(
      rows * len,
      [&](int64_t begin, int64_t end) {
        for (int64_t r = begin / len; r * len < end; ++r)
          segment(r, std::max(begin, r * len) - r * len, std::min(end, (r + 1) * len) - r * len);
      },
      kMinParallelEntries);
}

}  // namespace

template <typename S>
Tensor<S> Slice(const Tensor<S>& x, int axis_in, int64_t begin, int64_t end) {
  const int axis = x.shape().Axis(axis_in, "Slice");
  CheckSliceRange(x.shape(), axis, begin, end);
  const AxisView v = ViewAround(x.shape(), axis, "Slice");
  const int64_t block = (end - begin) * v.inner;
  auto y = Tensor<S>::Uninitialized(WithDim(x.shape(), axis, end - begin));
  ForEachRowSegment(v.outer, block, [&](int64_t o, int64_t lo, int64_t hi) {
    std::copy(x.data() + (o * v.n + begin) * v.inner + lo,
              x.data() + (o * v.n + begin) * v.inner + hi, y.data() + o * block + lo);
  });
  return y;
}

template <typename S>
Tensor<S> Concat(const std::vector<Tensor<S>>& xs, int axis_in) {
  std::vector<Shape> shapes;
  for (const Tensor<S>& x : xs) shapes.push_back(x.shape());
  const Shape shape = ConcatShape(shapes, axis_in);
  const int axis = shape.Axis(axis_in, "Concat");
  const AxisView v = ViewAround(shape, axis, "Concat");
  auto y = Tensor<S>::Uninitialized(shape);
  const int64_t row = v.n * v.inner;  // one o of the output
  int64_t offset = 0;                 // of the current input within a row
  for (const Tensor<S>& x : xs) {
    const int64_t block = x.dim(axis) * v.inner;
    const S* px = x.data();
    S* py = y.data() + offset;
    ForEachRowSegment(v.outer, block, [&](int64_t o, int64_t lo, int64_t hi) {
      std::copy(px + o * block + lo, px + o * block + hi, py + o * row + lo);
    });
    offset += block;
  }
  return y;
}

template <typename S>
Tensor<S> Gather(const Tensor<S>& x, int axis_in, const std::vector<int64_t>& index) {
  const int axis = x.shape().Axis(axis_in, "Gather");
  CheckGatherIndex(x.shape(), axis, index);
  const AxisView v = ViewAround(x.shape(), axis, "Gather");
  const int64_t k_out = static_cast<int64_t>(index.size());
  auto y = Tensor<S>::Uninitialized(WithDim(x.shape(), axis, k_out));
  ForEachRowSegment(v.outer * k_out, v.inner, [&](int64_t r, int64_t lo, int64_t hi) {
    const S* src = x.data() + (r / k_out * v.n + index[r % k_out]) * v.inner;
    std::copy(src + lo, src + hi, y.data() + r * v.inner + lo);
  });
  return y;
}

template <typename T>
Var<T> Slice(const Var<T>& x, int axis_in, int64_t begin, int64_t end) {
  Var<T> y(Slice(x.value(), axis_in, begin, end));
  if (NeedsGrad(x)) {
    const int axis = x.shape().Axis(axis_in, "Slice");
    Record(y, [x, axis, begin, end](const Tensor<T>& g) {
      // Add straight into the gradient buffer: only the sliced block is touched.
      const AxisView v = ViewAround(x.shape(), axis, "Slice");
      const int64_t block = (end - begin) * v.inner;
      T* g_x = x.GradBuffer().data();
      const T* pg = g.data();
      ForEachRowSegment(v.outer, block, [&](int64_t o, int64_t lo, int64_t hi) {
        T* dst = g_x + (o * v.n + begin) * v.inner;
        const T* src = pg + o * block;
        for (int64_t i = lo; i < hi; ++i) dst[i] += src[i];
      });
    });
  }
  return y;
}

template <typename T>
Var<T> Concat(const std::vector<Var<T>>& xs, int axis_in) {
  std::vector<Tensor<T>> values;
  bool needs_grad = false;
  for (const Var<T>& x : xs) {
    values.push_back(x.value());
    needs_grad = needs_grad || NeedsGrad(x);
  }
  Var<T> y(Concat(values, axis_in));
  if (needs_grad) {
    const int axis = y.shape().Axis(axis_in, "Concat");
    Record(y, [xs, axis](const Tensor<T>& g) {
      int64_t offset = 0;
      for (const Var<T>& x : xs) {
        const int64_t n = x.shape()[axis];
        if (x.requires_grad()) x.AccumulateGrad(Slice(g, axis, offset, offset + n));
        offset += n;
      }
    });
  }
  return y;
}

template <typename T>
Var<T> Gather(const Var<T>& x, int axis_in, const std::vector<int64_t>& index) {
  Var<T> y(Gather(x.value(), axis_in, index));
  if (NeedsGrad(x)) {
    const int axis = x.shape().Axis(axis_in, "Gather");
    Record(y, [x, axis, index](const Tensor<T>& g) {
      const AxisView v = ViewAround(x.shape(), axis, "Gather");
      const int64_t k_out = static_cast<int64_t>(index.size());
      T* g_x = x.GradBuffer().data();
      const T* pg = g.data();
      // A repeated index adds several rows into one: all rows of one o stay on one thread, in k
      // order, so that no two threads write one row and the sum keeps its serial order.
      ParallelFor(
          v.outer,
          [&](int64_t o0, int64_t o1) {
            for (int64_t o = o0; o < o1; ++o)
              for (int64_t k = 0; k < k_out; ++k) {
                T* dst = g_x + (o * v.n + index[k]) * v.inner;
                const T* src = pg + (o * k_out + k) * v.inner;
                for (int64_t i = 0; i < v.inner; ++i) dst[i] += src[i];
              }
          },
          MinChunkRows(k_out * v.inner));
    });
  }
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)                              \
  template Tensor<S> Slice(const Tensor<S>&, int, int64_t, int64_t); \
  template Tensor<S> Concat(const std::vector<Tensor<S>>&, int);     \
  template Tensor<S> Gather(const Tensor<S>&, int, const std::vector<int64_t>&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
FLOWCLAS_INSTANTIATE_KERNELS(uint8_t)  // integer label maps (batch splits and merges)
#define FLOWCLAS_INSTANTIATE_OPS(T)                            \
  template Var<T> Slice(const Var<T>&, int, int64_t, int64_t); \
  template Var<T> Concat(const std::vector<Var<T>>&, int);     \
  template Var<T> Gather(const Var<T>&, int, const std::vector<int64_t>&);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
