#include "graph/ops/softmax.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "graph/ops/axis_util.h"

namespace flowclas {

namespace {

// Softmax: y = e^(x - m) * e^(-l), with e^(x - m) kept from the sum (one exp per entry, and as
// accurate as dividing by the sum). LogSoftmax: y = (x - m) - l, never x - (m + l) (see
// MaxAndLogSum).
template <typename S>
Tensor<S> SoftmaxKernel(const Tensor<S>& x, int axis, bool take_log, const char* op) {
  using std::exp;
  const AxisView v = ViewAround(x.shape(), axis, op);
  auto y = Tensor<S>::Uninitialized(x.shape());
  if (v.n == 0) return y;
  std::vector<S> m, l;
  MaxAndLogSum(x, v, &m, &l, take_log ? nullptr : y.data());
  if (!take_log)
    for (S& s : l) s = exp(-s);
  ParallelForRows(v, [&](int64_t o, int64_t, int64_t offset) {
    const S* pm = m.data() + o * v.inner;
    const S* pl = l.data() + o * v.inner;
    const S* px = x.data() + offset;
    S* py = y.data() + offset;
    if (take_log) {
      for (int64_t i = 0; i < v.inner; ++i) py[i] = (px[i] - pm[i]) - pl[i];
    } else {
      for (int64_t i = 0; i < v.inner; ++i) py[i] *= pl[i];
    }
  });
  return y;
}

// sum_k a_k * b_k along the axis (b = nullptr: sum_k a_k), one value per slice, accumulated in
// double for float.
template <typename T>
std::vector<T> SliceDot(const Tensor<T>& a, const Tensor<T>* b, const AxisView& v) {
  using A = Accumulator<T>;
  std::vector<T> out(v.outer * v.inner);
  ParallelFor(
      v.outer,
      [&](int64_t o0, int64_t o1) {
        std::vector<A> acc(v.inner);
        for (int64_t o = o0; o < o1; ++o) {
          std::fill(acc.begin(), acc.end(), A(0));
          for (int64_t k = 0; k < v.n; ++k) {
            const int64_t base = (o * v.n + k) * v.inner;
            const T* pa = a.data() + base;
            if (b) {
              const T* pb = b->data() + base;
              for (int64_t i = 0; i < v.inner; ++i) acc[i] += A(pa[i]) * A(pb[i]);
            } else {
              for (int64_t i = 0; i < v.inner; ++i) acc[i] += A(pa[i]);
            }
          }
          for (int64_t i = 0; i < v.inner; ++i) out[o * v.inner + i] = static_cast<T>(acc[i]);
        }
      },
      MinChunkRows(v.n * v.inner));
  return out;
}

}  // namespace

template <typename S>
Tensor<S> Softmax(const Tensor<S>& x, int axis) {
  return SoftmaxKernel(x, axis, /*take_log=*/false, "Softmax");
}
template <typename S>
Tensor<S> LogSoftmax(const Tensor<S>& x, int axis) {
  return SoftmaxKernel(x, axis, /*take_log=*/true, "LogSoftmax");
}

template <typename T>
Var<T> Softmax(const Var<T>& x, int axis) {
  Var<T> y(Softmax(x.value(), axis));
  if (NeedsGrad(x)) {
    const Tensor<T> y_value = y.value();
    const AxisView v = ViewAround(x.shape(), axis, "Softmax");
    Record(y, [x, y_value, v](const Tensor<T>& g) {
      const std::vector<T> gy = SliceDot(g, &y_value, v);
      auto g_x = Tensor<T>::Uninitialized(g.shape());
      ParallelForRows(v, [&](int64_t o, int64_t, int64_t offset) {
        const T* pd = gy.data() + o * v.inner;
        const T* pg = g.data() + offset;
        const T* py = y_value.data() + offset;
        T* pgx = g_x.data() + offset;
        for (int64_t i = 0; i < v.inner; ++i) pgx[i] = py[i] * (pg[i] - pd[i]);
      });
      x.AccumulateGrad(g_x);
    });
  }
  return y;
}

template <typename T>
Var<T> LogSoftmax(const Var<T>& x, int axis) {
  Var<T> y(LogSoftmax(x.value(), axis));
  if (NeedsGrad(x)) {
    const Tensor<T> y_value = y.value();
    const AxisView v = ViewAround(x.shape(), axis, "LogSoftmax");
    Record(y, [x, y_value, v](const Tensor<T>& g) {
      using std::exp;
      const std::vector<T> gs = SliceDot(g, static_cast<const Tensor<T>*>(nullptr), v);
      auto g_x = Tensor<T>::Uninitialized(g.shape());
      ParallelForRows(v, [&](int64_t o, int64_t, int64_t offset) {
        const T* ps = gs.data() + o * v.inner;
        const T* pg = g.data() + offset;
        const T* py = y_value.data() + offset;
        T* pgx = g_x.data() + offset;
        for (int64_t i = 0; i < v.inner; ++i) pgx[i] = pg[i] - exp(py[i]) * ps[i];
      });
      x.AccumulateGrad(g_x);
    });
  }
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)              \
  template Tensor<S> Softmax(const Tensor<S>&, int); \
  template Tensor<S> LogSoftmax(const Tensor<S>&, int);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T)            \
  template Var<T> Softmax(const Var<T>&, int); \
  template Var<T> LogSoftmax(const Var<T>&, int);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
