#include "graph/ops/affine_update.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "graph/aligned_buffer.h"
#include "graph/ops/axis_util.h"

namespace flowclas {

namespace {

struct Dims {
  int64_t batch, c1, c2, pixels;
};

Dims CheckShapes(const Shape& x, const Shape& a) {
  if (x.rank() != 4 || x[1] < 2)
    ThrowShapeError("AffineUpdate", "x must be B x C x H x W with C >= 2", x);
  const Dims d{x[0], x[1] - x[1] / 2, x[1] / 2, x[2] * x[3]};
  if (a.rank() != 4 || a[0] != x[0] || a[1] != 2 * d.c2 || a[2] != x[2] || a[3] != x[3])
    ThrowShapeError("AffineUpdate",
                    "coefficients must be B x 2*C2 x H x W, C2 = " + std::to_string(d.c2), a, x);
  return d;
}

// th = tanh(r * k) and e = exp(sign * c * th) over a block of n entries (sign = -1 for the
// inverse), where k = 1 (kTanh) or 1 / c (kTanhScaled). The generic form serves double and jets;
// the float form is Eigen's vectorised tanh and exp.
template <typename S>
void ClampBlock(const S* r, int64_t n, double k, double c_sign, S* th, S* e) {
  using std::exp;
  using std::tanh;
  for (int64_t i = 0; i < n; ++i) {
    th[i] = tanh(r[i] * S(k));
    e[i] = exp(S(c_sign) * th[i]);
  }
}
template <>
void ClampBlock<float>(const float* r, int64_t n, double k, double c_sign, float* th, float* e) {
  using Array = Eigen::Array<float, Eigen::Dynamic, 1>;
  Eigen::Map<Array> t(th, n), ex(e, n);
  t = (Eigen::Map<const Array>(r, n) * static_cast<float>(k)).tanh();
  ex = (t * static_cast<float>(c_sign)).exp();
}

struct Params {
  double k;     // th = tanh(k r)
  double c;     // s = c th
  double sign;  // +1 forward, -1 inverse (e = exp(sign s), logdet = sign sum s)
  double ck;    // ds/dr = c k (1 - th^2)
};

Params ParamsOf(const AffineUpdateOptions& o) {
  const SoftClampOptions& c = o.soft_clamp;
  const double k = c.clamp_kind == SoftClampKind::kTanh ? 1.0 : 1.0 / c.clamp;
  return {k, c.clamp, o.inverse ? -1.0 : 1.0, c.clamp * k};
}

template <typename S>
std::pair<Tensor<S>, Tensor<S>> Forward(const Tensor<S>& x, const Tensor<S>& a,
                                        const AffineUpdateOptions& o) {
  const Dims d = CheckShapes(x.shape(), a.shape());
  const Params q = ParamsOf(o);
  auto y = Tensor<S>::Uninitialized(x.shape());
  auto logdet = Tensor<S>::Uninitialized(Shape{d.batch, 1, x.shape()[2], x.shape()[3]});
  const int64_t P = d.pixels, C = d.c1 + d.c2;
  ParallelForPixelBlocks(d.batch, d.pixels, [&](int64_t b, int64_t p0, int64_t n) {
    // Aligned: ClampBlock<float> vectorises over them (graph/aligned_buffer.h).
    alignas(kBufferAlignment) S th[kPixelBlock], e[kPixelBlock];
    const S* xb = x.data() + b * C * P + p0;
    const S* ab = a.data() + b * 2 * d.c2 * P + p0;
    S* yb = y.data() + b * C * P + p0;
    S* ld = logdet.data() + b * P + p0;
    for (int64_t k = 0; k < d.c1; ++k) std::copy(xb + k * P, xb + k * P + n, yb + k * P);
    for (int64_t i = 0; i < n; ++i) ld[i] = S(0);
    for (int64_t k = 0; k < d.c2; ++k) {
      const S* x2 = xb + (d.c1 + k) * P;
      const S* t = ab + (d.c2 + k) * P;
      S* y2 = yb + (d.c1 + k) * P;
      ClampBlock(ab + k * P, n, q.k, q.c * q.sign, th, e);
      if (!o.inverse) {
        for (int64_t i = 0; i < n; ++i) y2[i] = x2[i] * e[i] + t[i];
      } else {
        for (int64_t i = 0; i < n; ++i) y2[i] = (x2[i] - t[i]) * e[i];
      }
      for (int64_t i = 0; i < n; ++i) ld[i] += S(q.c * q.sign) * th[i];
    }
  });
  return {y, logdet};
}

// {g_x, g_a} from the cotangents g_y and g_ld (either may be undefined: zero).
template <typename T>
std::pair<Tensor<T>, Tensor<T>> Backward(const Tensor<T>& x, const Tensor<T>& a,
                                         const Tensor<T>& g_y, const Tensor<T>& g_ld,
                                         const AffineUpdateOptions& o) {
  const Dims d = CheckShapes(x.shape(), a.shape());
  const Params q = ParamsOf(o);
  auto g_x = Tensor<T>::Uninitialized(x.shape());
  auto g_a = Tensor<T>::Uninitialized(a.shape());
  const int64_t P = d.pixels, C = d.c1 + d.c2;
  const bool has_gy = g_y.defined(), has_gld = g_ld.defined();
  ParallelForPixelBlocks(d.batch, d.pixels, [&](int64_t b, int64_t p0, int64_t n) {
    alignas(kBufferAlignment) T th[kPixelBlock], e[kPixelBlock];
    const T* xb = x.data() + b * C * P + p0;
    const T* ab = a.data() + b * 2 * d.c2 * P + p0;
    const T* gyb = has_gy ? g_y.data() + b * C * P + p0 : nullptr;
    const T* gld = has_gld ? g_ld.data() + b * P + p0 : nullptr;
    T* gxb = g_x.data() + b * C * P + p0;
    T* gab = g_a.data() + b * 2 * d.c2 * P + p0;
    for (int64_t k = 0; k < d.c1; ++k) {
      if (has_gy)
        std::copy(gyb + k * P, gyb + k * P + n, gxb + k * P);
      else
        std::fill(gxb + k * P, gxb + k * P + n, T(0));
    }
    for (int64_t k = 0; k < d.c2; ++k) {
      const T* x2 = xb + (d.c1 + k) * P;
      const T* t = ab + (d.c2 + k) * P;
      const T* gy2 = has_gy ? gyb + (d.c1 + k) * P : nullptr;
      T* gx2 = gxb + (d.c1 + k) * P;
      T* gr = gab + k * P;
      T* gt = gab + (d.c2 + k) * P;
      ClampBlock(ab + k * P, n, q.k, q.c * q.sign, th, e);
      const T dr(q.ck), sign(q.sign);
      for (int64_t i = 0; i < n; ++i) {
        const T gy = has_gy ? gy2[i] : T(0);
        // forward: y2 = x2 e + t,  dy2/ds = x2 e;   inverse: y2 = (x2 - t) e,  dy2/ds = -y2
        const T dy_ds = o.inverse ? -(x2[i] - t[i]) * e[i] : x2[i] * e[i];
        const T gs = gy * dy_ds + (has_gld ? sign * gld[i] : T(0));
        gx2[i] = gy * e[i];
        gt[i] = o.inverse ? -gy * e[i] : gy;
        gr[i] = gs * dr * (T(1) - th[i] * th[i]);
      }
    }
  });
  return {g_x, g_a};
}

}  // namespace

template <typename S>
std::pair<Tensor<S>, Tensor<S>> AffineUpdate(const Tensor<S>& x, const Tensor<S>& a,
                                             const AffineUpdateOptions& options) {
  return Forward(x, a, options);
}

template <typename T>
std::pair<Var<T>, Var<T>> AffineUpdate(const Var<T>& x, const Var<T>& a,
                                       const AffineUpdateOptions& options) {
  auto [y_value, ld_value] = Forward(x.value(), a.value(), options);
  std::pair<Var<T>, Var<T>> out{Var<T>(std::move(y_value)), Var<T>(std::move(ld_value))};
  if (NeedsGrad(x, a)) {
    RecordPair<T>(out.first, out.second,
                  [x, a, options](const Tensor<T>& g_y, const Tensor<T>& g_ld) {
                    auto [g_x, g_a] = Backward(x.value(), a.value(), g_y, g_ld, options);
                    if (x.requires_grad()) x.AccumulateGrad(g_x);
                    if (a.requires_grad()) a.AccumulateGrad(g_a);
                  });
  }
  return out;
}

#define FLOWCLAS_INSTANTIATE_KERNEL(S)                                                      \
  template std::pair<Tensor<S>, Tensor<S>> AffineUpdate(const Tensor<S>&, const Tensor<S>&, \
                                                        const AffineUpdateOptions&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNEL)
#define FLOWCLAS_INSTANTIATE_OP(T)                                              \
  template std::pair<Var<T>, Var<T>> AffineUpdate(const Var<T>&, const Var<T>&, \
                                                  const AffineUpdateOptions&);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OP)

}  // namespace flowclas
