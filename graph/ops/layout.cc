#include "graph/ops/layout.h"

#include <algorithm>
#include <string>

#include "graph/parallel.h"

namespace flowclas {

namespace {

// dst (cols x rows) = src (rows x cols)^T, both row-major. Tiles of kTile x kTile keep the
// strided side of the copy inside L1 instead of striding through a whole feature map per element.
// Bands of kTile rows are shared out over the thread pool.
template <typename S>
void TransposeInto(const S* src, int64_t rows, int64_t cols, S* dst) {
  constexpr int64_t kTile = 32;
  ParallelFor((rows + kTile - 1) / kTile,
              [&](int64_t band0, int64_t band1) {
                for (int64_t r0 = band0 * kTile; r0 < std::min(rows, band1 * kTile); r0 += kTile) {
                  const int64_t r1 = std::min(rows, r0 + kTile);
                  for (int64_t c0 = 0; c0 < cols; c0 += kTile) {
                    const int64_t c1 = std::min(cols, c0 + kTile);
                    for (int64_t r = r0; r < r1; ++r)
                      for (int64_t c = c0; c < c1; ++c) dst[c * rows + r] = src[r * cols + c];
                  }
                }
              },
              MinChunkRows(kTile * cols));
}

void CheckRank(const Shape& s, int rank, const char* op, const char* what) {
  if (s.rank() != rank) ThrowShapeError(op, what, s);
}

}  // namespace

template <typename S>
Tensor<S> Reshape(const Tensor<S>& x, const Shape& shape) {
  return x.Reshaped(shape);
}

template <typename S>
Tensor<S> Transpose(const Tensor<S>& x) {
  CheckRank(x.shape(), 2, "Transpose", "needs a matrix");
  const int64_t rows = x.dim(0), cols = x.dim(1);
  auto y = Tensor<S>::Uninitialized(Shape{cols, rows});
  TransposeInto(x.data(), rows, cols, y.data());
  return y;
}

template <typename S>
Tensor<S> NchwToRows(const Tensor<S>& x) {
  CheckRank(x.shape(), 4, "NchwToRows", "needs a B x C x H x W tensor");
  const int64_t b = x.dim(0), c = x.dim(1), hw = x.dim(2) * x.dim(3);
  auto y = Tensor<S>::Uninitialized(Shape{b * hw, c});
  for (int64_t n = 0; n < b; ++n)
    TransposeInto(x.data() + n * c * hw, c, hw, y.data() + n * hw * c);
  return y;
}

template <typename S>
Tensor<S> RowsToNchw(const Tensor<S>& x, int64_t batch, int64_t height, int64_t width) {
  if (x.rank() != 2 || batch < 0 || height < 0 || width < 0 || x.dim(0) != batch * height * width)
    ThrowShapeError("RowsToNchw",
                    "needs (B*H*W) x C rows for B x H x W = " + std::to_string(batch) + " x " +
                        std::to_string(height) + " x " + std::to_string(width),
                    x.shape());
  const int64_t c = x.dim(1), hw = height * width;
  auto y = Tensor<S>::Uninitialized(Shape{batch, c, height, width});
  for (int64_t n = 0; n < batch; ++n)
    TransposeInto(x.data() + n * hw * c, hw, c, y.data() + n * c * hw);
  return y;
}

template <typename T>
Var<T> Reshape(const Var<T>& x, const Shape& shape) {
  Var<T> y(Reshape(x.value(), shape));
  if (NeedsGrad(x)) Record(y, [x](const Tensor<T>& g) { x.AccumulateGrad(g.Reshaped(x.shape())); });
  return y;
}

template <typename T>
Var<T> Transpose(const Var<T>& x) {
  Var<T> y(Transpose(x.value()));
  if (NeedsGrad(x)) Record(y, [x](const Tensor<T>& g) { x.AccumulateGrad(Transpose(g)); });
  return y;
}

template <typename T>
Var<T> NchwToRows(const Var<T>& x) {
  Var<T> y(NchwToRows(x.value()));
  if (NeedsGrad(x)) {
    Record(y, [x](const Tensor<T>& g) {
      x.AccumulateGrad(RowsToNchw(g, x.shape()[0], x.shape()[2], x.shape()[3]));
    });
  }
  return y;
}

template <typename T>
Var<T> RowsToNchw(const Var<T>& x, int64_t batch, int64_t height, int64_t width) {
  Var<T> y(RowsToNchw(x.value(), batch, height, width));
  if (NeedsGrad(x)) Record(y, [x](const Tensor<T>& g) { x.AccumulateGrad(NchwToRows(g)); });
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)                       \
  template Tensor<S> Reshape(const Tensor<S>&, const Shape&); \
  template Tensor<S> Transpose(const Tensor<S>&);             \
  template Tensor<S> NchwToRows(const Tensor<S>&);            \
  template Tensor<S> RowsToNchw(const Tensor<S>&, int64_t, int64_t, int64_t);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T)                     \
  template Var<T> Reshape(const Var<T>&, const Shape&); \
  template Var<T> Transpose(const Var<T>&);             \
  template Var<T> NchwToRows(const Var<T>&);            \
  template Var<T> RowsToNchw(const Var<T>&, int64_t, int64_t, int64_t);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
