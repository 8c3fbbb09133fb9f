#ifndef FLOWCLAS_GRAPH_OPS_AXIS_UTIL_H_
#define FLOWCLAS_GRAPH_OPS_AXIS_UTIL_H_

// Shared helpers of the reduction, softmax and normalisation kernels.
//
//   AxisView v = ViewAround(shape, axis);   // the tensor as [outer, n, inner] around `axis`
//   Accumulator<S>                          // the type sums of S are accumulated in
//   RealScalar<S>                           // the plain number type behind S (double for jets)
//   MaxAndLogSum(x, v, &m, &l)              // per slice: m = max_k x_k, l = log sum_k e^(x_k - m)
//   ParallelForRows(v, row)                 // row(o, k, offset) for every row, on the pool
//
// In NCHW, ViewAround(s, 1) is {N, C, H*W}: every channel plane of `inner` values is contiguous,
// so the kernels loop over the plane innermost and the compiler can vectorise it. For an N x C
// matrix, ViewAround(s, 1) is {N, C, 1}.
//
// Float sums are accumulated in double: a FlowCLAS BatchNorm reduces 8 * 32 * 64 = 16384 values
// per channel, where float accumulation would lose about four digits in the worst case.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "graph/parallel.h"
#include "graph/scalar.h"
#include "graph/tensor.h"

namespace flowclas {

template <typename S>
struct AccumulatorOf {
  using type = S;
};
template <>
struct AccumulatorOf<float> {
  using type = double;
};
template <typename S>
using Accumulator = typename AccumulatorOf<S>::type;

template <typename S>
struct RealScalarOf {
  using type = S;
};
template <typename T, int N>
struct RealScalarOf<ceres::Jet<T, N>> {
  using type = T;
};
template <typename S>
using RealScalar = typename RealScalarOf<S>::type;

struct AxisView {
  int64_t outer;  // product of the dimensions before the axis
  int64_t n;      // the axis' own size
  int64_t inner;  // product of the dimensions after it (the contiguous stride of the axis)
};

// `axis` may be negative; throws (naming `op`) when it is out of range.
inline AxisView ViewAround(const Shape& s, int axis, const char* op) {
  const int a = s.Axis(axis, op);
  AxisView v{1, s[a], 1};
  for (int i = 0; i < a; ++i) v.outer *= s[i];
  for (int i = a + 1; i < s.rank(); ++i) v.inner *= s[i];
  return v;
}

// Calls row(o, k, offset) for every row (o, k) of v — `inner` contiguous entries starting at
// `offset` = (o n + k) inner — sharing the rows out over the thread pool. For maps that write
// each row on its own (the result never depends on the thread count).
template <typename F>
void ParallelForRows(const AxisView& v, const F& row) {
  ParallelFor(
      v.outer * v.n,
      [&](int64_t begin, int64_t end) {
        for (int64_t r = begin; r < end; ++r) row(r / v.n, r % v.n, r * v.inner);
      },
      MinChunkRows(v.inner));
}

// Shape checks of the fused per-channel ops: x is B x C x H x W, a parameter is 1 x C x 1 x 1.
// They throw "<op>: <name> must be ..." with the shapes.
inline void CheckImages(const char* op, const char* name, const Shape& x) {
  if (x.rank() != 4) ThrowShapeError(op, std::string(name) + " must be B x C x H x W", x);
}
inline void CheckChannelParameter(const char* op, const char* name, const Shape& p,
                                  const Shape& x) {
  if (p != Shape{1, x[1], 1, 1})
    ThrowShapeError(op, std::string(name) + " must be 1 x C x 1 x 1", p, x);
}

// exp(k * p[c]) for every entry of a per-channel parameter held as a log (a log-scale, a
// log-sigma), e.g. k = -2 for the inverse variances of log_sigma.
template <typename S>
std::vector<S> ExpOfScaled(const Tensor<S>& p, double k) {
  using std::exp;
  std::vector<S> e(p.numel());
  for (int64_t c = 0; c < p.numel(); ++c) e[c] = exp(S(k) * p[c]);
  return e;
}

// Calls block(b, p0, n) for every block of at most kPixelBlock pixels [p0, p0 + n) of every image
// b of a B x C x H x W tensor (pixels = H W), sharing the blocks out over the pool. For kernels
// that combine the channels of a pixel (a channel sum, a coupling's log-det) in one task, in
// channel order: the result never depends on the thread count. A block's per-pixel temporaries
// (kPixelBlock entries, on the stack) stay in L1.
inline constexpr int64_t kPixelBlock = 512;
template <typename F>
void ParallelForPixelBlocks(int64_t batch, int64_t pixels, const F& block) {
  const int64_t per_image = (pixels + kPixelBlock - 1) / kPixelBlock;
  ParallelFor(batch * per_image, [&](int64_t begin, int64_t end) {
    for (int64_t task = begin; task < end; ++task) {
      const int64_t b = task / per_image, p0 = task % per_image * kPixelBlock;
      block(b, p0, std::min(kPixelBlock, pixels - p0));
    }
  });
}

// The two halves of a stable log-sum-exp along the axis of `v`, one value per slice ([outer *
// inner]): lse = m + l. Softmax-like ops use x - m - l rather than x - lse, since rounding the
// large m + l first would cost the small differences their digits (|x| = 1000 in float). A slice
// whose max is infinite is not shifted (m = 0): inf - inf would turn it into NaN. When
// `shifted_exp` is given (x's size), it receives e^(x - m), so that softmax needs no second exp per
// entry.
template <typename S>
void MaxAndLogSum(const Tensor<S>& x, const AxisView& v, std::vector<S>* max,
                  std::vector<S>* log_sum, S* shifted_exp = nullptr) {
  using std::exp;
  using std::log;
  using A = Accumulator<S>;
  max->resize(v.outer * v.inner);
  log_sum->resize(v.outer * v.inner);
  ParallelFor(
      v.outer,
      [&](int64_t o0, int64_t o1) {
        std::vector<A> acc(v.inner);
        for (int64_t o = o0; o < o1; ++o) {
          const S* px = x.data() + o * v.n * v.inner;
          S* m = max->data() + o * v.inner;
          for (int64_t i = 0; i < v.inner; ++i) m[i] = px[i];
          for (int64_t k = 1; k < v.n; ++k)
            for (int64_t i = 0; i < v.inner; ++i) {
              const S& xi = px[k * v.inner + i];
              if (RealPart(xi) > RealPart(m[i])) m[i] = xi;
            }
          for (int64_t i = 0; i < v.inner; ++i) {
            if (std::isinf(RealPart(m[i]))) m[i] = S(0);
            acc[i] = A(0);
          }
          S* pe = shifted_exp ? shifted_exp + o * v.n * v.inner : nullptr;
          for (int64_t k = 0; k < v.n; ++k) {
            if (pe) {
              for (int64_t i = 0; i < v.inner; ++i) {
                const S e = exp(px[k * v.inner + i] - m[i]);
                pe[k * v.inner + i] = e;
                acc[i] += A(e);
              }
            } else {
              for (int64_t i = 0; i < v.inner; ++i) acc[i] += A(exp(px[k * v.inner + i] - m[i]));
            }
          }
          for (int64_t i = 0; i < v.inner; ++i)
            (*log_sum)[o * v.inner + i] = static_cast<S>(log(acc[i]));
        }
      },
      MinChunkRows(v.n * v.inner));
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_AXIS_UTIL_H_
