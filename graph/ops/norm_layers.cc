#include "graph/ops/norm_layers.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "graph/ops/lane_sum.h"
#include "graph/parallel.h"

namespace flowclas {

namespace {

// Which statistic each entry of x [N, C, inner] uses. The entry (o, k, i) reads statistic
// Base(o, k) + i when the statistics vary along the plane (ChannelLayerNorm, kPerPixel = true),
// and Base(o, k) otherwise (GroupNorm, BatchNorm), so that every inner loop runs over one
// contiguous channel plane.
struct NormLayout {
  AxisView v;
  int64_t stat_o, stat_k, group;  // Base(o, k) = o * stat_o + (k / group) * stat_k
  int64_t num_stats;
  int64_t count;  // M: the entries that share one statistic
  int64_t Base(int64_t o, int64_t k) const { return o * stat_o + (k / group) * stat_k; }
};

AxisView ChannelView(const Shape& x, const Shape& weight, const Shape& bias, const char* op) {
  if (x.rank() < 2) ThrowShapeError(op, "input needs a channel axis [N, C, ...]", x);
  const AxisView v = ViewAround(x, 1, op);
  if (weight != Shape{v.n}) ThrowShapeError(op, "weight must be [C] for input", weight, x);
  if (bias != Shape{v.n}) ThrowShapeError(op, "bias must be [C] for input", bias, x);
  return v;
}

NormLayout LayerNormLayout(const AxisView& v) { return {v, v.inner, 0, 1, v.outer * v.inner, v.n}; }
NormLayout GroupNormLayout(const AxisView& v, int groups, const Shape& x) {
  if (groups < 1 || v.n % groups != 0)
    ThrowShapeError("GroupNorm", std::to_string(groups) + " groups do not divide the channels", x);
  const int64_t cg = v.n / groups;
  return {v, groups, 1, cg, v.outer * groups, cg * v.inner};
}
NormLayout BatchNormLayout(const AxisView& v) { return {v, 0, 1, 1, v.n, v.outer * v.inner}; }

// Runs plane(o, k) for every channel plane (o, k) on the thread pool. Planes that share per-pixel
// statistics (kPerPixel: every k of one o) stay on one thread, in k order, so each statistic
// still receives its terms in the serial order.
template <bool kPerPixel, typename F>
void ForEachPlane(const AxisView& v, const F& plane) {
  if constexpr (kPerPixel) {
    ParallelFor(
        v.outer,
        [&](int64_t begin, int64_t end) {
          for (int64_t o = begin; o < end; ++o)
            for (int64_t k = 0; k < v.n; ++k) plane(o, k);
        },
        MinChunkRows(v.n * v.inner));
  } else {
    ParallelForRows(v, [&](int64_t o, int64_t k, int64_t) { plane(o, k); });
  }
}

// Synchronised BatchNorm: `acc` summed element-wise over the processes (BatchNormOptions::sync).
template <typename A>
void SumOverProcesses(const CrossProcessSum* sync, std::vector<A>* acc) {
  if (!sync) return;
  if constexpr (std::is_same_v<A, double>) {
    (*sync)(acc->data(), static_cast<int64_t>(acc->size()));
  } else {
    throw std::invalid_argument("BatchNorm: synchronised statistics need float or double values");
  }
}

// Per-statistic mean and r = 1 / sqrt(var + eps), two-pass; the biased variance goes to `var`.
// A per-plane statistic is summed plane by plane (in parallel), the plane sums then added in plane
// order: the same terms in the same order for any thread count.
// With `sync` the sums run over every process's x (L.count is then the global M).
template <bool kPerPixel, typename S>
void ComputeStats(const Tensor<S>& x, const NormLayout& L, double eps, Tensor<S>* mean,
                  Tensor<S>* rstd, std::vector<Accumulator<S>>* var,
                  const CrossProcessSum* sync = nullptr) {
  using std::sqrt;
  using A = Accumulator<S>;
  const AxisView& v = L.v;
  std::vector<A> mu(L.num_stats, A(0)), sq(L.num_stats, A(0));
  std::vector<A> plane_sum(kPerPixel ? 0 : v.outer * v.n);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<A>& acc = pass == 0 ? mu : sq;
    ForEachPlane<kPerPixel>(v, [&](int64_t o, int64_t k) {
      const S* px = x.data() + (o * v.n + k) * v.inner;
      const A* pm = mu.data() + L.Base(o, k);
      if constexpr (kPerPixel) {
        A* pa = acc.data() + L.Base(o, k);
        if (pass == 0) {
          for (int64_t i = 0; i < v.inner; ++i) pa[i] += A(px[i]);
        } else {
          for (int64_t i = 0; i < v.inner; ++i) {
            const A d = A(px[i]) - pm[i];
            pa[i] += d * d;
          }
        }
      } else {
        const A m = pm[0];
        plane_sum[o * v.n + k] = pass == 0
                                     ? LaneSum<A>(v.inner, [px](int64_t i) { return A(px[i]); })
                                     : LaneSum<A>(v.inner, [px, m](int64_t i) {
                                         const A d = A(px[i]) - m;
                                         return d * d;
                                       });
      }
    });
    for (int64_t r = 0; r < static_cast<int64_t>(plane_sum.size()); ++r)
      acc[L.Base(r / v.n, r % v.n)] += plane_sum[r];
    SumOverProcesses(sync, &acc);
    if (pass == 0)
      for (A& m : mu) m /= A(static_cast<double>(L.count));
  }
  *mean = Tensor<S>::Uninitialized(Shape{L.num_stats});
  *rstd = Tensor<S>::Uninitialized(Shape{L.num_stats});
  if (var) var->resize(L.num_stats);
  for (int64_t s = 0; s < L.num_stats; ++s) {
    const A var_s = sq[s] / A(static_cast<double>(L.count));
    (*mean)[s] = static_cast<S>(mu[s]);
    (*rstd)[s] = static_cast<S>(A(1) / sqrt(var_s + A(eps)));
    if (var) (*var)[s] = var_s;
  }
}

// y = (x - mean) * rstd * weight[c] + bias[c], then max(y, 0) when kRelu (NaN passes, as in Relu).
template <bool kPerPixel, typename S, bool kRelu = false>
Tensor<S> ApplyNorm(const Tensor<S>& x, const NormLayout& L, const Tensor<S>& mean,
                    const Tensor<S>& rstd, const Tensor<S>& weight, const Tensor<S>& bias) {
  const AxisView& v = L.v;
  auto y = Tensor<S>::Uninitialized(x.shape());
  ParallelForRows(v, [&](int64_t o, int64_t k, int64_t offset) {
    const S* px = x.data() + offset;
    S* py = y.data() + offset;
    const S* pm = mean.data() + L.Base(o, k);
    const S* pr = rstd.data() + L.Base(o, k);
    const S wk = weight[k], bk = bias[k];
    if constexpr (kPerPixel) {
      for (int64_t i = 0; i < v.inner; ++i) py[i] = (px[i] - pm[i]) * (pr[i] * wk) + bk;
    } else {
      const S m = pm[0], a = pr[0] * wk;
      for (int64_t i = 0; i < v.inner; ++i) {
        const S value = (px[i] - m) * a + bk;
        py[i] = kRelu && RealPart(value) <= 0 ? S(0) : value;
      }
    }
  });
  return y;
}

// The vector-Jacobian product of ApplyNorm(ComputeStats(x)). With batch_stats false the
// statistics are constants (BatchNorm in inference) and g_x = r * g_xhat. Outputs left null are
// not computed. The sums are taken plane by plane and then added in plane order, as in
// ComputeStats; with `sync`, s1 and s2 are then summed over the processes.
template <bool kPerPixel, typename T>
void NormBackward(const Tensor<T>& g, const Tensor<T>& x, const NormLayout& L,
                  const Tensor<T>& mean, const Tensor<T>& rstd, const Tensor<T>& weight,
                  bool batch_stats, Tensor<T>* g_x, Tensor<T>* g_weight, Tensor<T>* g_bias,
                  const CrossProcessSum* sync = nullptr) {
  using A = Accumulator<T>;
  const AxisView& v = L.v;
  // s1 = sum_S g_xhat, s2 = sum_S g_xhat * xhat per statistic; gw, gb per channel; sg, sgx the
  // sums of g and g * xhat over each plane.
  std::vector<A> s1(L.num_stats, A(0)), s2(L.num_stats, A(0)), gw(v.n, A(0)), gb(v.n, A(0));
  std::vector<A> sg(v.outer * v.n), sgx(v.outer * v.n);
  ForEachPlane<kPerPixel>(v, [&](int64_t o, int64_t k) {
    const int64_t off = (o * v.n + k) * v.inner;
    const T* px = x.data() + off;
    const T* pg = g.data() + off;
    const T* pm = mean.data() + L.Base(o, k);
    const T* pr = rstd.data() + L.Base(o, k);
    A* p1 = s1.data() + L.Base(o, k);
    A* p2 = s2.data() + L.Base(o, k);
    const A wk(weight[k]);
    A sum_g(0), sum_gx(0);
    if constexpr (kPerPixel) {
      for (int64_t i = 0; i < v.inner; ++i) {
        const A xhat = (A(px[i]) - A(pm[i])) * A(pr[i]);
        const A gi(pg[i]);
        sum_g += gi;
        sum_gx += gi * xhat;
        p1[i] += gi * wk;
        p2[i] += gi * wk * xhat;
      }
    } else {  // one statistic per plane: two vectorised sums (the plane stays in L1 between them)
      const A m(pm[0]), r(pr[0]);
      sum_g = LaneSum<A>(v.inner, [pg](int64_t i) { return A(pg[i]); });
      sum_gx = LaneSum<A>(v.inner,
                          [pg, px, m, r](int64_t i) { return A(pg[i]) * ((A(px[i]) - m) * r); });
    }
    sg[o * v.n + k] = sum_g;
    sgx[o * v.n + k] = sum_gx;
  });
  for (int64_t r = 0; r < v.outer * v.n; ++r) {
    const int64_t o = r / v.n, k = r % v.n;
    if constexpr (!kPerPixel) {
      const A wk(weight[k]);
      s1[L.Base(o, k)] += sg[r] * wk;
      s2[L.Base(o, k)] += sgx[r] * wk;
    }
    gw[k] += sgx[r];
    gb[k] += sg[r];
  }
  if (g_weight) {
    *g_weight = Tensor<T>::Uninitialized(weight.shape());
    for (int64_t k = 0; k < v.n; ++k) (*g_weight)[k] = static_cast<T>(gw[k]);
  }
  if (g_bias) {
    *g_bias = Tensor<T>::Uninitialized(weight.shape());
    for (int64_t k = 0; k < v.n; ++k) (*g_bias)[k] = static_cast<T>(gb[k]);
  }
  if (!g_x) return;
  if (batch_stats) {
    SumOverProcesses(sync, &s1);
    SumOverProcesses(sync, &s2);
  }
  std::vector<T> m1(L.num_stats), m2(L.num_stats);
  const A inv_count = A(1) / A(static_cast<double>(L.count));
  for (int64_t s = 0; s < L.num_stats; ++s) {
    m1[s] = batch_stats ? static_cast<T>(s1[s] * inv_count) : T(0);
    m2[s] = batch_stats ? static_cast<T>(s2[s] * inv_count) : T(0);
  }
  *g_x = Tensor<T>::Uninitialized(x.shape());
  ParallelForRows(v, [&](int64_t o, int64_t k, int64_t off) {
    const T* px = x.data() + off;
    const T* pg = g.data() + off;
    T* po = g_x->data() + off;
    const int64_t b = L.Base(o, k);
    const T* pm = mean.data() + b;
    const T* pr = rstd.data() + b;
    const T* q1 = m1.data() + b;
    const T* q2 = m2.data() + b;
    const T wk = weight[k];
    if constexpr (kPerPixel) {
      for (int64_t i = 0; i < v.inner; ++i) {
        const T xhat = (px[i] - pm[i]) * pr[i];
        po[i] = pr[i] * (pg[i] * wk - q1[i] - xhat * q2[i]);
      }
    } else {
      const T m = pm[0], r = pr[0], a1 = q1[0], a2 = q2[0];
      for (int64_t i = 0; i < v.inner; ++i) {
        const T xhat = (px[i] - m) * r;
        po[i] = r * (pg[i] * wk - a1 - xhat * a2);
      }
    }
  });
}

// Relu's backward behind ApplyNorm (per-plane statistics): g where ApplyNorm's value, recomputed
// from x exactly as ApplyNorm computes it, is > 0 (or NaN), else 0 — the product g * dRelu, as
// Relu's own backward forms it (a product, not a branch: the mask is random, a branch on it
// mispredicts half the time and keeps the loop from vectorising).
template <typename T>
Tensor<T> ReluBackward(const Tensor<T>& g, const Tensor<T>& x, const NormLayout& L,
                       const Tensor<T>& mean, const Tensor<T>& rstd, const Tensor<T>& weight,
                       const Tensor<T>& bias) {
  const AxisView& v = L.v;
  auto out = Tensor<T>::Uninitialized(g.shape());
  ParallelForRows(v, [&](int64_t o, int64_t k, int64_t offset) {
    const T* px = x.data() + offset;
    const T* pg = g.data() + offset;
    T* po = out.data() + offset;
    const int64_t b = L.Base(o, k);
    const T m = mean[b], a = rstd[b] * weight[k], bk = bias[k];
    for (int64_t i = 0; i < v.inner; ++i) {
      const T keep = RealPart((px[i] - m) * a + bk) <= 0 ? T(0) : T(1);  // a select, vectorised
      po[i] = pg[i] * keep;
    }
  });
  return out;
}

// Records the backward of a normalisation layer whose statistics are `mean` and `rstd`; kRelu
// (per-plane statistics only) records Relu(ApplyNorm(..)) as one op.
template <bool kPerPixel, typename T, bool kRelu = false>
Var<T> TapedNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, const NormLayout& L,
                 const Tensor<T>& mean, const Tensor<T>& rstd, bool batch_stats,
                 const CrossProcessSum* sync = nullptr) {
  Var<T> y(ApplyNorm<kPerPixel, T, kRelu>(x.value(), L, mean, rstd, weight.value(), bias.value()));
  if (NeedsGrad(x, weight, bias)) {
    Record(y, [x, weight, bias, L, mean, rstd, batch_stats, sync](const Tensor<T>& g) {
      Tensor<T> g_x, g_w, g_b;
      const Tensor<T> g_norm =
          kRelu ? ReluBackward(g, x.value(), L, mean, rstd, weight.value(), bias.value()) : g;
      NormBackward<kPerPixel>(g_norm, x.value(), L, mean, rstd, weight.value(), batch_stats,
                              x.requires_grad() ? &g_x : nullptr,
                              weight.requires_grad() ? &g_w : nullptr,
                              bias.requires_grad() ? &g_b : nullptr, sync);
      if (x.requires_grad()) x.AccumulateGrad(g_x);
      if (weight.requires_grad()) weight.AccumulateGrad(g_w);
      if (bias.requires_grad()) bias.AccumulateGrad(g_b);
    });
  }
  return y;
}

// BatchNorm's layout; with options.sync in training, its count is the global M (summed over the
// processes).
template <typename S>
NormLayout BatchNormLayoutFor(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                              const BatchNormOptions& options) {
  NormLayout L = BatchNormLayout(ChannelView(x.shape(), weight.shape(), bias.shape(), "BatchNorm"));
  if (options.sync && options.training) {
    std::vector<double> count = {static_cast<double>(L.count)};
    SumOverProcesses(options.sync, &count);
    L.count = static_cast<int64_t>(count[0]);
  }
  return L;
}

// BatchNorm's statistics: from the batch (updating `state` when given) or from `state`.
template <typename S>
void BatchNormStats(const Tensor<S>& x, const NormLayout& L, BatchNormState<RealScalar<S>>* state,
                    const BatchNormOptions& options, Tensor<S>* mean, Tensor<S>* rstd) {
  using R = RealScalar<S>;
  const Shape c_shape{L.v.n};
  if (state && (state->running_mean.shape() != c_shape || state->running_var.shape() != c_shape))
    ThrowShapeError("BatchNorm", "running statistics must be [C] for input",
                    state->running_mean.shape(), x.shape());
  if (!options.training) {
    using std::sqrt;
    if (!state) throw std::invalid_argument("BatchNorm: inference mode needs running statistics");
    *mean = Tensor<S>(c_shape);
    *rstd = Tensor<S>(c_shape);
    for (int64_t c = 0; c < L.v.n; ++c) {
      (*mean)[c] = S(state->running_mean[c]);
      (*rstd)[c] = S(1.0 / sqrt(static_cast<double>(state->running_var[c]) + options.eps));
    }
    return;
  }
  if (L.count < 2)
    ThrowShapeError("BatchNorm", "training needs more than one value per channel", x.shape());
  std::vector<Accumulator<S>> var;
  ComputeStats<false>(x, L, options.eps, mean, rstd, &var, options.sync);
  if (!state) return;
  const double m = options.momentum;
  const double unbias = static_cast<double>(L.count) / static_cast<double>(L.count - 1);
  for (int64_t c = 0; c < L.v.n; ++c) {
    R& rm = state->running_mean[c];
    R& rv = state->running_var[c];
    rm = static_cast<R>((1 - m) * rm + m * RealPart((*mean)[c]));
    rv = static_cast<R>((1 - m) * rv + m * unbias * static_cast<double>(RealPart(var[c])));
  }
  ++state->num_batches_tracked;
}

}  // namespace

template <typename S>
Tensor<S> ChannelLayerNorm(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                           double eps) {
  const NormLayout L =
      LayerNormLayout(ChannelView(x.shape(), weight.shape(), bias.shape(), "ChannelLayerNorm"));
  Tensor<S> mean, rstd;
  ComputeStats<true>(x, L, eps, &mean, &rstd, nullptr);
  return ApplyNorm<true>(x, L, mean, rstd, weight, bias);
}

// ChannelLayerNorm's two passes for one contiguous row, its sums in Accumulator<S> taken as
// GroupNorm takes a contiguous plane's (LaneSum): vectorised, in an order fixed by d alone.
template <typename S>
void LayerNormRows(const S* x, int64_t rows, int64_t d, const S* weight, const S* bias, double eps,
                   S* y) {
  using std::sqrt;
  using A = Accumulator<S>;
  const A count(static_cast<double>(d));
  ParallelFor(
      rows,
      [&](int64_t r0, int64_t r1) {
        for (int64_t r = r0; r < r1; ++r) {
          const S* px = x + r * d;
          S* py = y + r * d;
          const A mu = LaneSum<A>(d, [px](int64_t k) { return A(px[k]); }) / count;
          const A sq = LaneSum<A>(d, [px, mu](int64_t k) {
            const A dev = A(px[k]) - mu;
            return dev * dev;
          });
          const S mean = static_cast<S>(mu);
          const S rstd = static_cast<S>(A(1) / sqrt(sq / count + A(eps)));
          for (int64_t k = 0; k < d; ++k) py[k] = (px[k] - mean) * (rstd * weight[k]) + bias[k];
        }
      },
      MinChunkRows(d));
}

namespace {

template <bool kRelu, typename S>
Tensor<S> GroupNormKernel(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                          int groups, double eps) {
  const char* op = kRelu ? "GroupNormRelu" : "GroupNorm";
  const NormLayout L =
      GroupNormLayout(ChannelView(x.shape(), weight.shape(), bias.shape(), op), groups, x.shape());
  Tensor<S> mean, rstd;
  ComputeStats<false>(x, L, eps, &mean, &rstd, nullptr);
  return ApplyNorm<false, S, kRelu>(x, L, mean, rstd, weight, bias);
}

template <bool kRelu, typename T>
Var<T> TapedGroupNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int groups,
                      double eps) {
  const char* op = kRelu ? "GroupNormRelu" : "GroupNorm";
  const NormLayout L =
      GroupNormLayout(ChannelView(x.shape(), weight.shape(), bias.shape(), op), groups, x.shape());
  Tensor<T> mean, rstd;
  ComputeStats<false>(x.value(), L, eps, &mean, &rstd, nullptr);
  return TapedNorm<false, T, kRelu>(x, weight, bias, L, mean, rstd, /*batch_stats=*/true);
}

}  // namespace

template <typename S>
Tensor<S> GroupNorm(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias, int groups,
                    double eps) {
  return GroupNormKernel<false>(x, weight, bias, groups, eps);
}
template <typename S>
Tensor<S> GroupNormRelu(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                        int groups, double eps) {
  return GroupNormKernel<true>(x, weight, bias, groups, eps);
}

template <typename S>
Tensor<S> BatchNorm(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                    BatchNormState<RealScalar<S>>* state, const BatchNormOptions& options) {
  const NormLayout L = BatchNormLayoutFor(x, weight, bias, options);
  Tensor<S> mean, rstd;
  BatchNormStats(x, L, state, options, &mean, &rstd);
  return ApplyNorm<false>(x, L, mean, rstd, weight, bias);
}

template <typename T>
Var<T> ChannelLayerNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, double eps) {
  const NormLayout L =
      LayerNormLayout(ChannelView(x.shape(), weight.shape(), bias.shape(), "ChannelLayerNorm"));
  Tensor<T> mean, rstd;
  ComputeStats<true>(x.value(), L, eps, &mean, &rstd, nullptr);
  return TapedNorm<true>(x, weight, bias, L, mean, rstd, /*batch_stats=*/true);
}

template <typename T>
Var<T> GroupNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int groups,
                 double eps) {
  return TapedGroupNorm<false>(x, weight, bias, groups, eps);
}
template <typename T>
Var<T> GroupNormRelu(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int groups,
                     double eps) {
  return TapedGroupNorm<true>(x, weight, bias, groups, eps);
}

template <typename T>
Var<T> BatchNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias,
                 BatchNormState<RealScalar<T>>* state, const BatchNormOptions& options) {
  const NormLayout L = BatchNormLayoutFor(x.value(), weight.value(), bias.value(), options);
  Tensor<T> mean, rstd;
  BatchNormStats(x.value(), L, state, options, &mean, &rstd);
  return TapedNorm<false>(x, weight, bias, L, mean, rstd, /*batch_stats=*/options.training,
                          options.training ? options.sync : nullptr);
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)                                                            \
  template Tensor<S> ChannelLayerNorm(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&,        \
                                      double);                                                     \
  template Tensor<S> GroupNorm(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&, int, double); \
  template Tensor<S> GroupNormRelu(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&, int,      \
                                   double);                                                        \
  template Tensor<S> BatchNorm(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&,               \
                               BatchNormState<RealScalar<S>>*, const BatchNormOptions&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T)                                                        \
  template void LayerNormRows(const T*, int64_t, int64_t, const T*, const T*, double, T*); \
  template Var<T> ChannelLayerNorm(const Var<T>&, const Var<T>&, const Var<T>&, double);   \
  template Var<T> GroupNorm(const Var<T>&, const Var<T>&, const Var<T>&, int, double);     \
  template Var<T> GroupNormRelu(const Var<T>&, const Var<T>&, const Var<T>&, int, double); \
  template Var<T> BatchNorm(const Var<T>&, const Var<T>&, const Var<T>&,                   \
                            BatchNormState<RealScalar<T>>*, const BatchNormOptions&);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
