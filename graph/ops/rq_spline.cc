#include "graph/ops/rq_spline.h"

#include <Eigen/Core>
#include <charconv>
#include <cmath>
#include <stdexcept>
#include <type_traits>

#include "graph/aligned_buffer.h"
#include "graph/ops/axis_util.h"
#include "graph/ops/pointwise.h"

namespace flowclas {

namespace {

constexpr const char* kOp = "RationalQuadraticSpline";

struct Dims {
  int64_t batch, channels, pixels, per_element;  // per_element = 3K - 1
};

Dims CheckShapes(const Shape& x, const Shape& params, const RQSplineOptions& o) {
  const std::string why = RQSplineOptionsError(o);
  if (!why.empty()) throw std::invalid_argument(std::string(kOp) + ": " + why);
  if (x.rank() != 4) ThrowShapeError(kOp, "x must be B x C x H x W", x);
  const Dims d{x[0], x[1], x[2] * x[3], RQSplineParamsPerElement(o.bins)};
  if (params.rank() != 4 || params[0] != x[0] || params[1] != x[1] * d.per_element ||
      params[2] != x[2] || params[3] != x[3])
    ThrowShapeError(kOp,
                    "params must be B x C*(3K-1) x H x W, 3K-1 = " + std::to_string(d.per_element),
                    params, x);
  return d;
}

// The options as scalars of the kernel's type.
template <typename S>
struct Constants {
  explicit Constants(const RQSplineOptions& o)
      : bins(o.bins),
        bound_value(o.bound),
        bound(o.bound),
        two_bound(2 * o.bound),
        min_width(o.min_bin_width),
        width_share(1 - o.min_bin_width * o.bins),
        min_height(o.min_bin_height),
        height_share(1 - o.min_bin_height * o.bins),
        min_derivative(o.min_derivative),
        temperature(o.temperature) {
    // nflows' end derivative, min_d + softplus(log(e^(1 - min_d) - 1)): 1 up to rounding.
    const double pad = std::log(std::exp(1 - o.min_derivative) - 1);
    end_derivative = S(o.min_derivative + SoftplusFn{}(pad));
  }
  // In [-B, B] (nflows' inside_interval_mask, both ends included); NaN is outside.
  bool Inside(const S& v) const {
    return RealPart(v) >= -bound_value && RealPart(v) <= bound_value;
  }
  int64_t bins;
  double bound_value;
  S bound, two_bound, min_width, width_share, min_height, height_share, min_derivative, temperature,
      end_derivative;
};

// e^v in place over n entries: libm (and jets) in general, Eigen's vectorised exp for float.
template <typename S>
void ExpInPlace(S* v, int64_t n) {
  using std::exp;
  for (int64_t i = 0; i < n; ++i) v[i] = exp(v[i]);
}
template <>
void ExpInPlace<float>(float* v, int64_t n) {
  using Array = Eigen::Array<float, Eigen::Dynamic, 1>;
  Eigen::Map<Array> a(v, n);
  a = a.exp();
}

// One channel's knots over a block of n pixels, entry j of pixel i at [j n + i]: the softmaxes
// of the width and height logits (K x n, kept for the backward) and the knots x_j, y_j
// (K + 1 x n).
template <typename S>
class KnotBlock {
 public:
  KnotBlock(int64_t bins, int64_t n)
      : n_(n),
        width_softmax_(bins * n),
        height_softmax_(bins * n),
        x_knots_((bins + 1) * n),
        y_knots_((bins + 1) * n),
        scratch_(n) {}

  // From the channel's params (u: its first logit at pixel 0 of the block; planes `stride` apart).
  void Compute(const S* u, int64_t stride, const Constants<S>& q) {
    const int64_t K = q.bins;
    Softmax(u, stride, K, q.temperature, width_softmax_.data());
    Knots(width_softmax_.data(), K, q.min_width, q.width_share, q, x_knots_.data());
    Softmax(u + K * stride, stride, K, q.temperature, height_softmax_.data());
    Knots(height_softmax_.data(), K, q.min_height, q.height_share, q, y_knots_.data());
  }

  // The bin of value v at pixel i among the x knots (forward) or the y knots (inverse).
  int64_t BinOf(const S& v, int64_t i, int64_t bins, bool inverse) const {
    const S* knots = inverse ? y_knots_.data() : x_knots_.data();
    int64_t k = 0;
    for (int64_t j = 1; j < bins; ++j) k += RealPart(v) >= RealPart(knots[j * n_ + i]);
    return k;
  }
  const S& x_knot(int64_t j, int64_t i) const { return x_knots_[j * n_ + i]; }
  const S& y_knot(int64_t j, int64_t i) const { return y_knots_[j * n_ + i]; }
  const S& width_softmax(int64_t j, int64_t i) const { return width_softmax_[j * n_ + i]; }
  const S& height_softmax(int64_t j, int64_t i) const { return height_softmax_[j * n_ + i]; }

 private:
  // sm = softmax over j of u_j / tau, per pixel, shifted by the max as torch's softmax.
  void Softmax(const S* u, int64_t stride, int64_t K, const S& tau, S* sm) {
    S* m = scratch_.data();
    for (int64_t i = 0; i < n_; ++i) m[i] = u[i] / tau;
    for (int64_t j = 1; j < K; ++j)
      for (int64_t i = 0; i < n_; ++i) {
        const S v = u[j * stride + i] / tau;
        if (RealPart(v) > RealPart(m[i])) m[i] = v;
      }
    for (int64_t j = 0; j < K; ++j)
      for (int64_t i = 0; i < n_; ++i) sm[j * n_ + i] = u[j * stride + i] / tau - m[i];
    ExpInPlace(sm, K * n_);
    for (int64_t i = 0; i < n_; ++i) m[i] = sm[i];
    for (int64_t j = 1; j < K; ++j)
      for (int64_t i = 0; i < n_; ++i) m[i] += sm[j * n_ + i];
    for (int64_t j = 0; j < K; ++j)
      for (int64_t i = 0; i < n_; ++i) sm[j * n_ + i] /= m[i];
  }

  // knots_0 = -B, knots_j = 2B sum_{i<j} (min + share sm_i) - B, knots_K = B.
  void Knots(const S* sm, int64_t K, const S& min, const S& share, const Constants<S>& q,
             S* knots) {
    S* acc = scratch_.data();
    for (int64_t i = 0; i < n_; ++i) {
      acc[i] = S(0);
      knots[i] = -q.bound;
      knots[K * n_ + i] = q.bound;
    }
    for (int64_t j = 0; j + 1 < K; ++j)
      for (int64_t i = 0; i < n_; ++i) {
        acc[i] += min + share * sm[j * n_ + i];
        knots[(j + 1) * n_ + i] = q.two_bound * acc[i] - q.bound;
      }
  }

  int64_t n_;
  // Aligned, so that the vectorised exp splits them the same way in every run
  // (graph/aligned_buffer.h).
  AlignedBuffer<S> width_softmax_, height_softmax_, x_knots_, y_knots_, scratch_;
};

// The bin an element falls in: its left knot (xk, yk), its width w and height h, and the
// derivatives d0, d1 at its two knots.
template <typename S>
struct Bin {
  S xk, w, yk, h, d0, d1;
};

// min_d + softplus(u), an inner knot's derivative; with `slope` (T real), also its derivative in
// u, from a jet (graph/ops/pointwise.h), whose real part is the same number.
template <typename S>
S InnerDerivative(const S& u, const Constants<S>& q, S* slope) {
  if constexpr (std::is_floating_point_v<S>) {
    if (slope) {
      const ceres::Jet<S, 1> sp = SoftplusFn{}(ceres::Jet<S, 1>(u, 0));
      *slope = sp.v[0];
      return q.min_derivative + sp.a;
    }
  }
  return q.min_derivative + SoftplusFn{}(u);
}

// Bin k of pixel i; u_d: the channel's first inner-derivative value at pixel 0 of the block. With
// slope0 / slope1, also dd0/du and dd1/du of the inner-derivative values they come from (0 at an
// end).
template <typename S>
Bin<S> BinAt(const KnotBlock<S>& kb, int64_t k, int64_t i, const S* u_d, int64_t stride,
             const Constants<S>& q, S* slope0 = nullptr, S* slope1 = nullptr) {
  Bin<S> bin;
  bin.xk = kb.x_knot(k, i);
  bin.w = kb.x_knot(k + 1, i) - bin.xk;
  bin.yk = kb.y_knot(k, i);
  bin.h = kb.y_knot(k + 1, i) - bin.yk;
  if (slope0) *slope0 = S(0);
  if (slope1) *slope1 = S(0);
  bin.d0 = k == 0 ? q.end_derivative : InnerDerivative(u_d[(k - 1) * stride + i], q, slope0);
  bin.d1 = k == q.bins - 1 ? q.end_derivative : InnerDerivative(u_d[k * stride + i], q, slope1);
  return bin;
}

// y and log dy/dx for x in the bin (nflows' forward branch, term for term).
template <typename S>
void ForwardInBin(const Bin<S>& n, const S& x, S* y, S* logdet) {
  using std::log;
  const S s = n.h / n.w;
  const S xi = (x - n.xk) / n.w;
  const S xi1 = xi * (S(1) - xi);
  const S num = n.h * (s * xi * xi + n.d0 * xi1);
  const S den = s + (n.d0 + n.d1 - S(2) * s) * xi1;
  *y = n.yk + num / den;
  const S om = S(1) - xi;
  const S dnum = s * s * (n.d1 * xi * xi + S(2) * s * xi1 + n.d0 * om * om);
  *logdet = log(dnum) - S(2) * log(den);
}

// x and -log dy/dx at x for y in the bin (nflows' inverse branch, term for term).
template <typename S>
void InverseInBin(const Bin<S>& n, const S& y, S* x, S* logdet) {
  using std::log;
  using std::sqrt;
  const S s = n.h / n.w;
  const S r = y - n.yk;
  const S e = n.d0 + n.d1 - S(2) * s;
  const S a = r * e + n.h * (s - n.d0);
  const S b = n.h * n.d0 - r * e;
  const S c = -s * r;
  const S disc = b * b - S(4) * a * c;
  // In exact arithmetic disc >= 0 (nflows asserts it) and the root lies in [0, 1]; in float, for
  // extreme bins (logits far apart), rounding can leave either, so disc is taken as at least 0
  // and the root clamped into the bin, where the log-det's terms are positive.
  const S quotient = S(2) * c / (-b - (RealPart(disc) > 0 ? sqrt(disc) : S(0)));
  const S root = RealPart(quotient) < 0 ? S(0) : RealPart(quotient) > 1 ? S(1) : quotient;
  *x = root * n.w + n.xk;
  const S xi1 = root * (S(1) - root);
  const S den = s + e * xi1;
  const S om = S(1) - root;
  const S dnum = s * s * (n.d1 * root * root + S(2) * s * xi1 + n.d0 * om * om);
  *logdet = -(log(dnum) - S(2) * log(den));
}

// Reverse mode through ForwardInBin: the adjoints of x and of the bin from g_y and g_ld, each
// step's line the adjoint of one line of the forward, last line first.
template <typename T>
void ForwardInBinGrad(const Bin<T>& n, const T& x, const T& g_y, const T& g_ld, Bin<T>* g, T* g_x) {
  const T s = n.h / n.w;
  const T xi = (x - n.xk) / n.w;
  const T xi1 = xi * (1 - xi);
  const T e = n.d0 + n.d1 - 2 * s;
  const T nn = s * xi * xi + n.d0 * xi1;
  const T num = n.h * nn;
  const T den = s + e * xi1;
  const T om = 1 - xi;
  const T qq = n.d1 * xi * xi + 2 * s * xi1 + n.d0 * om * om;  // dnum = s^2 qq
  // y = yk + num / den;  logdet = 2 log s + log qq - 2 log den
  g->yk = g_y;
  const T g_num = g_y / den;
  const T g_den = -g_y * num / (den * den) - 2 * g_ld / den;
  T g_s = 2 * g_ld / s;
  const T g_qq = g_ld / qq;
  // qq = d1 xi^2 + 2 s xi1 + d0 om^2
  g->d1 = g_qq * xi * xi;
  g_s += 2 * g_qq * xi1;
  T g_xi1 = 2 * g_qq * s;
  g->d0 = g_qq * om * om;
  T g_xi = g_qq * (2 * n.d1 * xi - 2 * n.d0 * om);
  // den = s + e xi1;  e = d0 + d1 - 2 s
  g_s += g_den;
  const T g_e = g_den * xi1;
  g_xi1 += g_den * e;
  g->d0 += g_e;
  g->d1 += g_e;
  g_s -= 2 * g_e;
  // num = h nn;  nn = s xi^2 + d0 xi1
  g->h = g_num * nn;
  const T g_nn = g_num * n.h;
  g_s += g_nn * xi * xi;
  g_xi += 2 * g_nn * s * xi;
  g->d0 += g_nn * xi1;
  g_xi1 += g_nn * n.d0;
  // xi1 = xi (1 - xi)
  g_xi += g_xi1 * (1 - 2 * xi);
  // s = h / w;  xi = (x - xk) / w
  g->h += g_s / n.w;
  g->w = -g_s * s / n.w - g_xi * xi / n.w;
  *g_x = g_xi / n.w;
  g->xk = -g_xi / n.w;
}

// Reverse mode through InverseInBin, the same way (g_ld: the adjoint of its -log dy/dx).
template <typename T>
void InverseInBinGrad(const Bin<T>& n, const T& y, const T& g_x, const T& g_ld, Bin<T>* g, T* g_y) {
  using std::sqrt;
  const T s = n.h / n.w;
  const T r = y - n.yk;
  const T e = n.d0 + n.d1 - 2 * s;
  const T a = r * e + n.h * (s - n.d0);
  const T b = n.h * n.d0 - r * e;
  const T c = -s * r;
  const T disc = b * b - 4 * a * c;
  const bool clamped = !(disc > 0);  // as InverseInBin: sq = 0 there, and constant
  const T sq = clamped ? T(0) : sqrt(disc);
  const T den_root = -b - sq;
  const T quotient = 2 * c / den_root;
  const bool root_clamped = quotient < 0 || quotient > 1;  // as InverseInBin: constant there
  const T root = quotient < 0 ? T(0) : quotient > 1 ? T(1) : quotient;
  const T xi1 = root * (1 - root);
  const T den = s + e * xi1;
  const T om = 1 - root;
  const T qq = n.d1 * root * root + 2 * s * xi1 + n.d0 * om * om;
  // x = root w + xk;  logdet = -(2 log s + log qq - 2 log den)
  const T g_l = -g_ld;
  T g_root = g_x * n.w;
  g->w = g_x * root;
  g->xk = g_x;
  T g_s = 2 * g_l / s;
  const T g_qq = g_l / qq;
  const T g_den = -2 * g_l / den;
  // qq = d1 root^2 + 2 s xi1 + d0 om^2
  g->d1 = g_qq * root * root;
  g_s += 2 * g_qq * xi1;
  T g_xi1 = 2 * g_qq * s;
  g->d0 = g_qq * om * om;
  g_root += g_qq * (2 * n.d1 * root - 2 * n.d0 * om);
  // den = s + e xi1
  g_s += g_den;
  T g_e = g_den * xi1;
  g_xi1 += g_den * e;
  // xi1 = root (1 - root)
  g_root += g_xi1 * (1 - 2 * root);
  // root = 2c / den_root;  den_root = -b - sq;  sq = sqrt(b^2 - 4ac)
  if (root_clamped) g_root = 0;
  T g_c = 2 * g_root / den_root;
  const T g_den_root = -g_root * root / den_root;
  T g_b = -g_den_root;
  const T g_disc = clamped ? T(0) : -g_den_root / (2 * sq);
  g_b += 2 * b * g_disc;
  const T g_a = -4 * c * g_disc;
  g_c -= 4 * a * g_disc;
  // c = -s r;  b = h d0 - r e;  a = r e + h (s - d0)
  g_s -= g_c * r;
  T g_r = -g_c * s;
  g->h = g_b * n.d0 + g_a * (s - n.d0);
  g->d0 += g_b * n.h - g_a * n.h;
  g_r += -g_b * e + g_a * e;
  g_e += -g_b * r + g_a * r;
  g_s += g_a * n.h;
  // e = d0 + d1 - 2 s;  r = y - yk;  s = h / w
  g->d0 += g_e;
  g->d1 += g_e;
  g_s -= 2 * g_e;
  *g_y = g_r;
  g->yk = -g_r;
  g->h += g_s / n.w;
  g->w -= g_s * s / n.w;
}

// One element's share of the adjoints of its K width (or height) logits, from those of its bin's
// left knot (g_knot) and size (g_size). Knots 1..K-1 are 2B sum_{j<i} (min + share sm_j) - B;
// with left and right the adjoints of the cumulative sums at knots k and k + 1 (times 2B share),
// the softmax's backward gives logit j
//   tau^-1 sm_j (a_j - dot),   a_j = [j < k] left + [j <= k] right,   dot = sum_j sm_j a_j.
template <typename T>
struct LogitAdjoints {
  T left, right, dot;
};
template <typename T>
LogitAdjoints<T> LogitsGrad(const T* sm, int64_t n, int64_t i, int64_t k, const T& g_knot,
                            const T& g_size, const Constants<T>& q, const T& share) {
  const T f = q.two_bound * share;
  LogitAdjoints<T> a{k >= 1 ? f * (g_knot - g_size) : T(0), k + 1 <= q.bins - 1 ? f * g_size : T(0),
                     T(0)};
  T below = 0;  // sum_{j<k} sm_j
  for (int64_t j = 0; j < k; ++j) below += sm[j * n + i];
  a.dot = below * a.left + (below + sm[k * n + i]) * a.right;
  return a;
}

template <typename S>
std::pair<Tensor<S>, Tensor<S>> Forward(const Tensor<S>& x, const Tensor<S>& params,
                                        const RQSplineOptions& o, bool inverse) {
  const Dims d = CheckShapes(x.shape(), params.shape(), o);
  const Constants<S> q(o);
  auto y = Tensor<S>::Uninitialized(x.shape());
  auto logdet = Tensor<S>::Uninitialized(Shape{d.batch, 1, x.shape()[2], x.shape()[3]});
  const int64_t P = d.pixels, C = d.channels, L = d.per_element, K = o.bins;
  ParallelForPixelBlocks(d.batch, P, [&](int64_t b, int64_t p0, int64_t n) {
    KnotBlock<S> kb(K, n);
    S* ld = logdet.data() + b * P + p0;
    for (int64_t i = 0; i < n; ++i) ld[i] = S(0);
    for (int64_t c = 0; c < C; ++c) {
      const S* xc = x.data() + (b * C + c) * P + p0;
      const S* u = params.data() + (b * C + c) * L * P + p0;
      S* yc = y.data() + (b * C + c) * P + p0;
      kb.Compute(u, P, q);
      for (int64_t i = 0; i < n; ++i) {
        if (!q.Inside(xc[i])) {
          yc[i] = xc[i];  // the linear tails
          continue;
        }
        const Bin<S> bin = BinAt(kb, kb.BinOf(xc[i], i, K, inverse), i, u + 2 * K * P, P, q);
        S l;
        if (inverse)
          InverseInBin(bin, xc[i], &yc[i], &l);
        else
          ForwardInBin(bin, xc[i], &yc[i], &l);
        ld[i] += l;
      }
    }
  });
  return {y, logdet};
}

// {g_x, g_params} from the cotangents g_y and g_ld (either may be undefined: zero). Per block and
// channel, a pass over the pixels finds each one's bin and the adjoints of its bin; a pass over
// the 3K - 1 parameter planes then writes every logit's gradient (zero outside [-B, B]).
template <typename T>
std::pair<Tensor<T>, Tensor<T>> Backward(const Tensor<T>& x, const Tensor<T>& params,
                                         const Tensor<T>& g_y, const Tensor<T>& g_ld,
                                         const RQSplineOptions& o, bool inverse) {
  const Dims d = CheckShapes(x.shape(), params.shape(), o);
  const Constants<T> q(o);
  auto g_x = Tensor<T>::Uninitialized(x.shape());
  auto g_params = Tensor<T>::Uninitialized(params.shape());
  const int64_t P = d.pixels, C = d.channels, L = d.per_element, K = o.bins;
  const bool has_gy = g_y.defined(), has_gld = g_ld.defined();
  const T inv_tau = T(1) / q.temperature;
  ParallelForPixelBlocks(d.batch, P, [&](int64_t b, int64_t p0, int64_t n) {
    KnotBlock<T> kb(K, n);
    // Per pixel: its bin (-1 in the tails), the adjoints of its width and height logits, and
    // those of the inner-derivative values at its bin's two knots.
    AlignedBuffer<int64_t> bin(n);
    AlignedBuffer<LogitAdjoints<T>> gw(n), gh(n);
    AlignedBuffer<T> gd0(n), gd1(n);
    const T* gld = has_gld ? g_ld.data() + b * P + p0 : nullptr;
    for (int64_t c = 0; c < C; ++c) {
      const T* xc = x.data() + (b * C + c) * P + p0;
      const T* u = params.data() + (b * C + c) * L * P + p0;
      const T* u_d = u + 2 * K * P;
      const T* gy = has_gy ? g_y.data() + (b * C + c) * P + p0 : nullptr;
      T* gxc = g_x.data() + (b * C + c) * P + p0;
      T* gu = g_params.data() + (b * C + c) * L * P + p0;
      kb.Compute(u, P, q);
      for (int64_t i = 0; i < n; ++i) {
        const T g_out = has_gy ? gy[i] : T(0);
        if (!q.Inside(xc[i])) {
          gxc[i] = g_out;  // the identity tails
          bin[i] = -1;
          continue;
        }
        const int64_t k = kb.BinOf(xc[i], i, K, inverse);
        T slope0, slope1;
        const Bin<T> at = BinAt(kb, k, i, u_d, P, q, &slope0, &slope1);
        Bin<T> g;
        const T g_l = has_gld ? gld[i] : T(0);
        if (inverse)
          InverseInBinGrad(at, xc[i], g_out, g_l, &g, &gxc[i]);
        else
          ForwardInBinGrad(at, xc[i], g_out, g_l, &g, &gxc[i]);
        bin[i] = k;
        gw[i] = LogitsGrad(&kb.width_softmax(0, 0), n, i, k, g.xk, g.w, q, q.width_share);
        gh[i] = LogitsGrad(&kb.height_softmax(0, 0), n, i, k, g.yk, g.h, q, q.height_share);
        gd0[i] = g.d0 * slope0;
        gd1[i] = g.d1 * slope1;
      }
      for (int64_t j = 0; j < K; ++j)
        for (int64_t i = 0; i < n; ++i) {
          const int64_t k = bin[i];
          gu[j * P + i] =
              k < 0 ? T(0)
                    : kb.width_softmax(j, i) * inv_tau *
                          ((j < k ? gw[i].left : T(0)) + (j <= k ? gw[i].right : T(0)) - gw[i].dot);
          gu[(K + j) * P + i] =
              k < 0 ? T(0)
                    : kb.height_softmax(j, i) * inv_tau *
                          ((j < k ? gh[i].left : T(0)) + (j <= k ? gh[i].right : T(0)) - gh[i].dot);
        }
      // d_k = min_d + softplus(u_d[k - 1]) at the inner knots only.
      for (int64_t j = 0; j + 1 < K; ++j)
        for (int64_t i = 0; i < n; ++i)
          gu[(2 * K + j) * P + i] =
              (j + 1 == bin[i] ? gd0[i] : T(0)) + (j == bin[i] ? gd1[i] : T(0));
    }
  });
  return {g_x, g_params};
}

}  // namespace

std::string RQSplineOptionsError(const RQSplineOptions& o) {
  auto text = [](double v) {  // the shortest text that reads back to v
    char buf[32];
    return std::string(buf, std::to_chars(buf, buf + sizeof(buf), v).ptr);
  };
  // The upper bound is far above any use, so that a typo fails here rather than in the
  // allocator (the subnet gives 3K - 1 values per channel).
  if (o.bins < 1 || o.bins > 4096)
    return "option bins: must be from 1 to 4096, got " + std::to_string(o.bins);
  if (!(o.bound > 0) || !std::isfinite(o.bound))
    return "option bound: must be > 0 and finite, got " + text(o.bound);
  const struct {
    const char* name;
    double value;
  } minima[] = {{"min_bin_width", o.min_bin_width}, {"min_bin_height", o.min_bin_height}};
  for (const auto& m : minima) {
    if (!(m.value > 0))
      return std::string("option ") + m.name + ": must be > 0, got " + text(m.value);
    if (m.value * o.bins > 1)
      return std::string("option ") + m.name + ": " + m.name + " * bins must be <= 1, got " +
             text(m.value) + " * " + std::to_string(o.bins);
  }
  if (!(o.min_derivative > 0) || !(o.min_derivative < 1))
    return "option min_derivative: must be in (0, 1), got " + text(o.min_derivative);
  if (!(o.temperature > 0) || !std::isfinite(o.temperature))
    return "option temperature: must be > 0 and finite, got " + text(o.temperature);
  return "";
}

template <typename S>
std::pair<Tensor<S>, Tensor<S>> RationalQuadraticSpline(const Tensor<S>& x, const Tensor<S>& params,
                                                        const RQSplineOptions& options,
                                                        bool inverse) {
  return Forward(x, params, options, inverse);
}

template <typename T>
std::pair<Var<T>, Var<T>> RationalQuadraticSpline(const Var<T>& x, const Var<T>& params,
                                                  const RQSplineOptions& options, bool inverse) {
  auto [y_value, ld_value] = Forward(x.value(), params.value(), options, inverse);
  std::pair<Var<T>, Var<T>> out{Var<T>(std::move(y_value)), Var<T>(std::move(ld_value))};
  if (NeedsGrad(x, params)) {
    RecordPair<T>(out.first, out.second,
                  [x, params, options, inverse](const Tensor<T>& g_y, const Tensor<T>& g_ld) {
                    auto [g_x, g_params] =
                        Backward(x.value(), params.value(), g_y, g_ld, options, inverse);
                    if (x.requires_grad()) x.AccumulateGrad(g_x);
                    if (params.requires_grad()) params.AccumulateGrad(g_params);
                  });
  }
  return out;
}

#define FLOWCLAS_INSTANTIATE_KERNEL(S)                              \
  template std::pair<Tensor<S>, Tensor<S>> RationalQuadraticSpline( \
      const Tensor<S>&, const Tensor<S>&, const RQSplineOptions&, bool);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNEL)
#define FLOWCLAS_INSTANTIATE_OP(T)                                                         \
  template std::pair<Var<T>, Var<T>> RationalQuadraticSpline(const Var<T>&, const Var<T>&, \
                                                             const RQSplineOptions&, bool);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OP)

}  // namespace flowclas
