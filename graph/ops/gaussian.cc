#include "graph/ops/gaussian.h"

#include <vector>

#include "graph/ops/axis_util.h"
#include "graph/ops/lane_sum.h"

namespace flowclas {

namespace {

void CheckShapes(const Shape& z, const Shape& mu, const Shape& log_sigma) {
  CheckImages("GaussianLogDensity", "z", z);
  CheckChannelParameter("GaussianLogDensity", "mu", mu, z);
  CheckChannelParameter("GaussianLogDensity", "log_sigma", log_sigma, z);
}

}  // namespace

template <typename S>
Tensor<S> GaussianLogDensity(const Tensor<S>& z, const Tensor<S>& mu, const Tensor<S>& log_sigma) {
  using A = Accumulator<S>;
  CheckShapes(z.shape(), mu.shape(), log_sigma.shape());
  const int64_t B = z.shape()[0], C = z.shape()[1], P = z.shape()[2] * z.shape()[3];
  const std::vector<S> s2 = ExpOfScaled(log_sigma, -2.0);  // the inverse variances
  auto y = Tensor<S>::Uninitialized(Shape{B, 1, z.shape()[2], z.shape()[3]});
  ParallelForPixelBlocks(B, P, [&](int64_t b, int64_t p0, int64_t n) {
    A acc[kPixelBlock];
    for (int64_t i = 0; i < n; ++i) acc[i] = A(0);
    for (int64_t c = 0; c < C; ++c) {
      const S* pz = z.data() + (b * C + c) * P + p0;
      const A m(mu[c]), h(S(-0.5) * s2[c]), ls(log_sigma[c]);
      for (int64_t i = 0; i < n; ++i) {
        const A d = A(pz[i]) - m;
        acc[i] += d * d * h - ls;
      }
    }
    S* py = y.data() + b * P + p0;
    for (int64_t i = 0; i < n; ++i) py[i] = static_cast<S>(acc[i]);
  });
  return y;
}

template <typename T>
Var<T> GaussianLogDensity(const Var<T>& z, const Var<T>& mu, const Var<T>& log_sigma) {
  Var<T> y(GaussianLogDensity(z.value(), mu.value(), log_sigma.value()));
  if (!NeedsGrad(z, mu, log_sigma)) return y;
  Record(y, [z, mu, log_sigma](const Tensor<T>& g) {
    using A = Accumulator<T>;
    const Tensor<T>& zv = z.value();
    const int64_t B = zv.shape()[0], C = zv.shape()[1], P = zv.shape()[2] * zv.shape()[3];
    const std::vector<T> s2 = ExpOfScaled(log_sigma.value(), -2.0);
    const bool want_z = z.requires_grad();
    Tensor<T> g_z = want_z ? Tensor<T>::Uninitialized(zv.shape()) : Tensor<T>();
    // Per (image, channel) plane: sum g (z - mu) and sum g (z - mu)^2; added over images below.
    std::vector<A> sum_gd(B * C), sum_gdd(B * C);
    ParallelFor(
        B * C,
        [&](int64_t begin, int64_t end) {
          for (int64_t r = begin; r < end; ++r) {
            const int64_t b = r / C, c = r % C;
            const T* pz = zv.data() + r * P;
            const T* pg = g.data() + b * P;
            const T m = mu.value()[c];
            if (want_z) {
              T* pgz = g_z.data() + r * P;
              const T k = -s2[c];
              for (int64_t i = 0; i < P; ++i) pgz[i] = pg[i] * (pz[i] - m) * k;
            }
            sum_gd[r] = LaneSum<A>(P, [=](int64_t i) { return A(pg[i]) * (A(pz[i]) - A(m)); });
            sum_gdd[r] = LaneSum<A>(P, [=](int64_t i) {
              const A d = A(pz[i]) - A(m);
              return A(pg[i]) * d * d;
            });
          }
        },
        MinChunkRows(P));
    if (want_z) z.AccumulateGrad(g_z);
    if (!mu.requires_grad() && !log_sigma.requires_grad()) return;
    const A sum_g = LaneSum<A>(B * P, [&g](int64_t i) { return A(g[i]); });
    auto g_mu = Tensor<T>::Uninitialized(mu.shape());
    auto g_ls = Tensor<T>::Uninitialized(log_sigma.shape());
    for (int64_t c = 0; c < C; ++c) {
      A gd(0), gdd(0);
      for (int64_t b = 0; b < B; ++b) {
        gd += sum_gd[b * C + c];
        gdd += sum_gdd[b * C + c];
      }
      g_mu[c] = static_cast<T>(gd * A(s2[c]));
      g_ls[c] = static_cast<T>(gdd * A(s2[c]) - sum_g);  // sum g (u^2 - 1)
    }
    if (mu.requires_grad()) mu.AccumulateGrad(g_mu);
    if (log_sigma.requires_grad()) log_sigma.AccumulateGrad(g_ls);
  });
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNEL(S) \
  template Tensor<S> GaussianLogDensity(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNEL)
#define FLOWCLAS_INSTANTIATE_OP(T) \
  template Var<T> GaussianLogDensity(const Var<T>&, const Var<T>&, const Var<T>&);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OP)

}  // namespace flowclas
