#include "graph/ops/normalize.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "graph/aligned_buffer.h"
#include "graph/ops/axis_util.h"

namespace flowclas {

namespace {

// y = x / max(||x||, eps). Writes 1/d per slice to inv_d and whether the norm was used (1) or
// clamped (0) to active, when they are given.
template <typename S>
Tensor<S> L2NormalizeKernel(const Tensor<S>& x, int axis, double eps, Tensor<S>* inv_d,
                            Tensor<S>* active) {
  using std::sqrt;
  using A = Accumulator<S>;
  const AxisView v = ViewAround(x.shape(), axis, "L2Normalize");
  Tensor<S> y(x.shape());
  if (inv_d) *inv_d = Tensor<S>(Shape{v.outer * v.inner});
  if (active) *active = Tensor<S>(Shape{v.outer * v.inner});
  AlignedBuffer<A> ss(v.inner);
  AlignedBuffer<S> scale(v.inner);
  for (int64_t o = 0; o < v.outer; ++o) {
    const S* px = x.data() + o * v.n * v.inner;
    S* py = y.data() + o * v.n * v.inner;
    for (int64_t i = 0; i < v.inner; ++i) ss[i] = A(0);
    for (int64_t k = 0; k < v.n; ++k)
      for (int64_t i = 0; i < v.inner; ++i) {
        const A xi(px[k * v.inner + i]);
        ss[i] += xi * xi;
      }
    for (int64_t i = 0; i < v.inner; ++i) {
      // Compare squares: the branch must not take sqrt (whose jet derivative is 0/0 at zero).
      const bool use_norm = RealPart(ss[i]) > eps * eps;
      scale[i] = use_norm ? static_cast<S>(A(1) / sqrt(ss[i])) : S(1.0 / eps);
      if (inv_d) (*inv_d)[o * v.inner + i] = scale[i];
      if (active) (*active)[o * v.inner + i] = S(use_norm ? 1 : 0);
    }
    for (int64_t k = 0; k < v.n; ++k)
      for (int64_t i = 0; i < v.inner; ++i) py[k * v.inner + i] = px[k * v.inner + i] * scale[i];
  }
  return y;
}

}  // namespace

template <typename S>
Tensor<S> L2Normalize(const Tensor<S>& x, int axis, double eps) {
  return L2NormalizeKernel<S>(x, axis, eps, nullptr, nullptr);
}

template <typename T>
Var<T> L2Normalize(const Var<T>& x, int axis, double eps) {
  if (!NeedsGrad(x)) return Var<T>(L2Normalize(x.value(), axis, eps));
  Tensor<T> inv_d, active;
  Var<T> y(L2NormalizeKernel(x.value(), axis, eps, &inv_d, &active));
  const Tensor<T> y_value = y.value();
  const AxisView v = ViewAround(x.shape(), axis, "L2Normalize");
  Record(y, [x, y_value, inv_d, active, v](const Tensor<T>& g) {
    using A = Accumulator<T>;
    Tensor<T> g_x(g.shape());
    std::vector<A> dot(v.inner);
    std::vector<T> c(v.inner);
    for (int64_t o = 0; o < v.outer; ++o) {
      const int64_t off = o * v.n * v.inner;
      const T* pg = g.data() + off;
      const T* py = y_value.data() + off;
      T* pgx = g_x.data() + off;
      std::fill(dot.begin(), dot.end(), A(0));
      for (int64_t k = 0; k < v.n; ++k)
        for (int64_t i = 0; i < v.inner; ++i)
          dot[i] += A(pg[k * v.inner + i]) * A(py[k * v.inner + i]);
      for (int64_t i = 0; i < v.inner; ++i) c[i] = static_cast<T>(dot[i]) * active[o * v.inner + i];
      const T* pd = inv_d.data() + o * v.inner;
      for (int64_t k = 0; k < v.n; ++k)
        for (int64_t i = 0; i < v.inner; ++i) {
          const int64_t j = k * v.inner + i;
          pgx[j] = (pg[j] - py[j] * c[i]) * pd[i];
        }
    }
    x.AccumulateGrad(g_x);
  });
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S) \
  template Tensor<S> L2Normalize(const Tensor<S>&, int, double);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T) template Var<T> L2Normalize(const Var<T>&, int, double);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
