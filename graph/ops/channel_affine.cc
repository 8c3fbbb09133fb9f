#include "graph/ops/channel_affine.h"

#include <vector>

#include "graph/ops/axis_util.h"
#include "graph/ops/lane_sum.h"

namespace flowclas {

namespace {

void CheckShapes(const Shape& x, const Shape& shift, const Shape& log_scale) {
  CheckImages("ChannelAffine", "x", x);
  CheckChannelParameter("ChannelAffine", "shift", shift, x);
  CheckChannelParameter("ChannelAffine", "log_scale", log_scale, x);
}

// e_c = exp(-log_scale_c) forward, exp(log_scale_c) inverse.
template <typename S>
std::vector<S> Scales(const Tensor<S>& log_scale, bool inverse) {
  return ExpOfScaled(log_scale, inverse ? 1.0 : -1.0);
}

}  // namespace

template <typename S>
Tensor<S> ChannelAffine(const Tensor<S>& x, const Tensor<S>& shift, const Tensor<S>& log_scale,
                        bool inverse) {
  CheckShapes(x.shape(), shift.shape(), log_scale.shape());
  const AxisView v = ViewAround(x.shape(), 1, "ChannelAffine");
  const std::vector<S> e = Scales(log_scale, inverse);
  auto y = Tensor<S>::Uninitialized(x.shape());
  ParallelForRows(v, [&](int64_t, int64_t c, int64_t offset) {
    const S* px = x.data() + offset;
    S* py = y.data() + offset;
    const S b = shift[c], s = e[c];
    if (inverse) {
      for (int64_t i = 0; i < v.inner; ++i) py[i] = px[i] * s + b;
    } else {
      for (int64_t i = 0; i < v.inner; ++i) py[i] = (px[i] - b) * s;
    }
  });
  return y;
}

template <typename T>
Var<T> ChannelAffine(const Var<T>& x, const Var<T>& shift, const Var<T>& log_scale, bool inverse) {
  Var<T> y(ChannelAffine(x.value(), shift.value(), log_scale.value(), inverse));
  if (!NeedsGrad(x, shift, log_scale)) return y;
  Record(y, [x, shift, log_scale, inverse](const Tensor<T>& g) {
    using A = Accumulator<T>;
    const AxisView v = ViewAround(x.shape(), 1, "ChannelAffine");
    const std::vector<T> e = Scales(log_scale.value(), inverse);
    const bool want_x = x.requires_grad();
    Tensor<T> g_x = want_x ? Tensor<T>::Uninitialized(x.shape()) : Tensor<T>();
    // Per (image, channel) plane: sum g, and sum g (x - shift) [forward] or sum g x [inverse].
    std::vector<A> sum_g(v.outer * v.n), sum_gx(v.outer * v.n);
    ParallelForRows(v, [&](int64_t o, int64_t c, int64_t offset) {
      const T* pg = g.data() + offset;
      const T* px = x.value().data() + offset;
      const T s = e[c];
      if (want_x) {
        T* pgx = g_x.data() + offset;
        for (int64_t i = 0; i < v.inner; ++i) pgx[i] = pg[i] * s;
      }
      const A b = inverse ? A(0) : A(shift.value()[c]);
      const int64_t r = o * v.n + c;
      sum_g[r] = LaneSum<A>(v.inner, [pg](int64_t i) { return A(pg[i]); });
      sum_gx[r] = LaneSum<A>(v.inner, [pg, px, b](int64_t i) { return A(pg[i]) * (A(px[i]) - b); });
    });
    if (want_x) x.AccumulateGrad(g_x);
    if (!shift.requires_grad() && !log_scale.requires_grad()) return;
    auto g_shift = Tensor<T>::Uninitialized(shift.shape());
    auto g_log_scale = Tensor<T>::Uninitialized(log_scale.shape());
    const A sign = inverse ? A(1) : A(-1);
    for (int64_t c = 0; c < v.n; ++c) {
      A sg(0), sgx(0);
      for (int64_t o = 0; o < v.outer; ++o) {
        sg += sum_g[o * v.n + c];
        sgx += sum_gx[o * v.n + c];
      }
      g_shift[c] = static_cast<T>(inverse ? sg : sign * A(e[c]) * sg);
      g_log_scale[c] = static_cast<T>(sign * A(e[c]) * sgx);
    }
    if (shift.requires_grad()) shift.AccumulateGrad(g_shift);
    if (log_scale.requires_grad()) log_scale.AccumulateGrad(g_log_scale);
  });
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNEL(S) \
  template Tensor<S> ChannelAffine(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&, bool);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNEL)
#define FLOWCLAS_INSTANTIATE_OP(T) \
  template Var<T> ChannelAffine(const Var<T>&, const Var<T>&, const Var<T>&, bool);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OP)

}  // namespace flowclas
