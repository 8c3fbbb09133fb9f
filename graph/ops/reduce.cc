#include "graph/ops/reduce.h"

#include <array>
#include <cmath>
#include <string>

#include "graph/aligned_buffer.h"
#include "graph/ops/axis_util.h"
#include "graph/ops/broadcast.h"
#include "graph/ops/lane_sum.h"
#include "graph/parallel.h"

namespace flowclas {

namespace {

// Where a reduction over `axes` leaves its result: `keep` has the reduced dimensions set to 1,
// `out` is what the caller sees, `count` is how many inputs meet in each output.
struct ReducePlan {
  Shape keep, out;
  int64_t count;
};

ReducePlan PlanReduce(const Shape& x, const std::vector<int>& axes, bool keepdim, const char* op) {
  if (axes.empty()) ThrowShapeError(op, "no axes given (call it without axes to reduce all)", x);
  std::array<bool, Shape::kMaxRank> reduced{};
  for (int axis : axes) {
    const int a = x.Axis(axis, op);
    if (reduced[a])
      ThrowShapeError(op, "axis " + std::to_string(axis) + " given more than once", x);
    reduced[a] = true;
  }
  ReducePlan p{x, Shape(), 1};
  std::vector<int64_t> out_dims;
  for (int i = 0; i < x.rank(); ++i) {
    if (reduced[i]) {
      p.count *= x[i];
      p.keep[i] = 1;
    }
    if (!reduced[i] || keepdim) out_dims.push_back(reduced[i] ? 1 : x[i]);
  }
  p.out = Shape(out_dims.begin(), out_dims.end());
  return p;
}

ReducePlan PlanFull(const Shape& x) {
  std::vector<int> axes;
  for (int i = 0; i < x.rank(); ++i) axes.push_back(i);
  if (axes.empty()) return {x, x, 1};  // a scalar reduces to itself
  return PlanReduce(x, axes, /*keepdim=*/false, "Sum");
}

// y = scale * (x summed down to p.keep), reshaped to p.out.
template <typename S>
Tensor<S> SumKernel(const Tensor<S>& x, const ReducePlan& p, double scale) {
  using A = Accumulator<S>;
  AlignedBuffer<A> acc(p.keep.numel(), A(0));
  const std::array<int64_t, 4> d = Dims4(x.shape()), st = BroadcastStrides4(p.keep);
  ForEachReducedRow(d, st, [&](int64_t i0, int64_t i1, int64_t i2) {
    const S* px = x.data() + ((i0 * d[1] + i1) * d[2] + i2) * d[3];
    A* pa = acc.data() + i0 * st[0] + i1 * st[1] + i2 * st[2];
    if (st[3] == 0) {  // the contiguous row folds into one output
      *pa += LaneSum<A>(d[3], [px](int64_t i3) { return A(px[i3]); });
    } else {
      for (int64_t i3 = 0; i3 < d[3]; ++i3) pa[i3] += A(px[i3]);
    }
  });
  auto y = Tensor<S>::Uninitialized(p.out);
  for (int64_t i = 0; i < y.numel(); ++i) y[i] = static_cast<S>(acc[i] * A(scale));
  return y;
}

// The adjoint of SumKernel: g_x = scale * g copied along the reduced dimensions.
template <typename T>
Tensor<T> ExpandKernel(const Tensor<T>& g, const Shape& x_shape, const ReducePlan& p,
                       double scale) {
  auto g_x = Tensor<T>::Uninitialized(x_shape);
  const std::array<int64_t, 4> d = Dims4(x_shape), st = BroadcastStrides4(p.keep);
  const T c = static_cast<T>(scale);
  ParallelFor(
      d[0] * d[1] * d[2],
      [&](int64_t begin, int64_t end) {
        for (int64_t r = begin; r < end; ++r) {
          const std::array<int64_t, 3> i = RowIndices(d, r);
          const T* pr = g.data() + i[0] * st[0] + i[1] * st[1] + i[2] * st[2];
          T* po = g_x.data() + r * d[3];
          if (st[3] == 0) {
            const T v = c * pr[0];
            for (int64_t i3 = 0; i3 < d[3]; ++i3) po[i3] = v;
          } else {
            for (int64_t i3 = 0; i3 < d[3]; ++i3) po[i3] = c * pr[i3];
          }
        }
      },
      MinChunkRows(d[3]));
  return g_x;
}

template <typename T>
Var<T> TapedSum(const Var<T>& x, const ReducePlan& p, double scale) {
  Var<T> y(SumKernel(x.value(), p, scale));
  if (NeedsGrad(x)) {
    const Shape x_shape = x.shape();
    Record(y, [x, x_shape, p, scale](const Tensor<T>& g) {
      x.AccumulateGrad(ExpandKernel(g, x_shape, p, scale));
    });
  }
  return y;
}

Shape KeepAxis(const Shape& s, int axis) {
  Shape k = s;
  k[axis] = 1;
  return k;
}

}  // namespace

template <typename S>
Tensor<S> Sum(const Tensor<S>& x) {
  return SumKernel(x, PlanFull(x.shape()), 1.0);
}
template <typename S>
Tensor<S> Mean(const Tensor<S>& x) {
  return SumKernel(x, PlanFull(x.shape()), 1.0 / static_cast<double>(x.numel()));
}
template <typename S>
Tensor<S> Sum(const Tensor<S>& x, const std::vector<int>& axes, bool keepdim) {
  return SumKernel(x, PlanReduce(x.shape(), axes, keepdim, "Sum"), 1.0);
}
template <typename S>
Tensor<S> Mean(const Tensor<S>& x, const std::vector<int>& axes, bool keepdim) {
  const ReducePlan p = PlanReduce(x.shape(), axes, keepdim, "Mean");
  return SumKernel(x, p, 1.0 / static_cast<double>(p.count));
}

template <typename S>
Tensor<S> LogSumExp(const Tensor<S>& x, int axis, bool keepdim) {
  const AxisView v = ViewAround(x.shape(), axis, "LogSumExp");
  if (v.n == 0) ThrowShapeError("LogSumExp", "cannot reduce an empty axis", x.shape());
  const int a = x.shape().Axis(axis, "LogSumExp");
  std::vector<S> m, l;
  MaxAndLogSum(x, v, &m, &l);
  Tensor<S> y(KeepAxis(x.shape(), a));
  for (int64_t j = 0; j < y.numel(); ++j) y[j] = m[j] + l[j];
  if (keepdim) return y;
  std::vector<int64_t> dims;
  for (int i = 0; i < x.rank(); ++i)
    if (i != a) dims.push_back(x.dim(i));
  return y.Reshaped(Shape(dims.begin(), dims.end()));
}

template <typename T>
Var<T> Sum(const Var<T>& x) {
  return TapedSum(x, PlanFull(x.shape()), 1.0);
}
template <typename T>
Var<T> Mean(const Var<T>& x) {
  return TapedSum(x, PlanFull(x.shape()), 1.0 / static_cast<double>(x.numel()));
}
template <typename T>
Var<T> Sum(const Var<T>& x, const std::vector<int>& axes, bool keepdim) {
  return TapedSum(x, PlanReduce(x.shape(), axes, keepdim, "Sum"), 1.0);
}
template <typename T>
Var<T> Mean(const Var<T>& x, const std::vector<int>& axes, bool keepdim) {
  const ReducePlan p = PlanReduce(x.shape(), axes, keepdim, "Mean");
  return TapedSum(x, p, 1.0 / static_cast<double>(p.count));
}

template <typename T>
Var<T> LogSumExp(const Var<T>& x, int axis, bool keepdim) {
  Var<T> y(LogSumExp(x.value(), axis, keepdim));
  if (NeedsGrad(x)) {
    const int a = x.shape().Axis(axis, "LogSumExp");
    const Tensor<T> y_keep = y.value().Reshaped(KeepAxis(x.shape(), a));
    Record(y, [x, a, y_keep](const Tensor<T>& g) {
      using std::exp;
      const AxisView v = ViewAround(x.shape(), a, "LogSumExp");
      auto g_x = Tensor<T>::Uninitialized(x.shape());
      ParallelForRows(v, [&](int64_t o, int64_t, int64_t offset) {
        const T* pg = g.data() + o * v.inner;
        const T* py = y_keep.data() + o * v.inner;
        const T* px = x.value().data() + offset;
        T* pgx = g_x.data() + offset;
        for (int64_t i = 0; i < v.inner; ++i) pgx[i] = pg[i] * exp(px[i] - py[i]);
      });
      x.AccumulateGrad(g_x);
    });
  }
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)                                     \
  template Tensor<S> Sum(const Tensor<S>&);                                 \
  template Tensor<S> Mean(const Tensor<S>&);                                \
  template Tensor<S> Sum(const Tensor<S>&, const std::vector<int>&, bool);  \
  template Tensor<S> Mean(const Tensor<S>&, const std::vector<int>&, bool); \
  template Tensor<S> LogSumExp(const Tensor<S>&, int, bool);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T)                                   \
  template Var<T> Sum(const Var<T>&);                                 \
  template Var<T> Mean(const Var<T>&);                                \
  template Var<T> Sum(const Var<T>&, const std::vector<int>&, bool);  \
  template Var<T> Mean(const Var<T>&, const std::vector<int>&, bool); \
  template Var<T> LogSumExp(const Var<T>&, int, bool);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
