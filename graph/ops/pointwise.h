#ifndef FLOWCLAS_GRAPH_OPS_POINTWISE_H_
#define FLOWCLAS_GRAPH_OPS_POINTWISE_H_

// Pointwise functions, each written once as a scalar functor templated on the scalar type.
//
// The forward pass evaluates the functor on ceres::Jet<T, 1>(x, 1): the jet's real part is
// f(x) and its dual part is f'(x), so the derivative is never written by hand and cannot drift
// from the function. Backward is then g_x = g_y * f'(x), with f'(x) saved from the forward pass.
//
//   Exp      e^x                          Softplus  log(1 + e^x)  (stable for large |x|)
//   Log      log x                        Relu      max(x, 0)     (f'(0) = 0)
//   Tanh     tanh x                       Square    x^2
//   Sigmoid  1 / (1 + e^-x)  (stable)     Sqrt      sqrt x
//   Abs      |x|             (f'(0) = 1)  SoftClamp(c)        c tanh(x)    (FlowCLAS official)
//                                         SoftClampScaled(c)  c tanh(x/c)  (current FrEIA)
//
// A new pointwise op is a functor with `template <typename S> S operator()(const S&) const` and a
// `static constexpr const char* kName`; Pointwise(x, MyFn{}) then works on Var and Tensor alike.
// Branches must test RealPart(x) so that jets take the same branch as plain numbers.

#include <cmath>

#include "graph/ops/broadcast.h"
#include "graph/parallel.h"
#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

struct ExpFn {
  static constexpr const char* kName = "Exp";
  template <typename S> S operator()(const S& x) const { using std::exp; return exp(x); }
};
struct LogFn {
  static constexpr const char* kName = "Log";
  template <typename S> S operator()(const S& x) const { using std::log; return log(x); }
};
struct TanhFn {
  static constexpr const char* kName = "Tanh";
  template <typename S> S operator()(const S& x) const { using std::tanh; return tanh(x); }
};
struct SigmoidFn {
  static constexpr const char* kName = "Sigmoid";
  template <typename S> S operator()(const S& x) const {
    using std::exp;
    if (RealPart(x) >= 0) return S(1) / (S(1) + exp(-x));
    const S e = exp(x);  // no overflow for very negative x
    return e / (S(1) + e);
  }
};
struct SoftplusFn {
  static constexpr const char* kName = "Softplus";
  template <typename S> S operator()(const S& x) const {
    using std::exp;
    using std::log1p;
    // log(1 + e^x) = max(x, 0) + log(1 + e^-|x|)
    if (RealPart(x) > 0) return x + log1p(exp(-x));
    return log1p(exp(x));
  }
};
struct ReluFn {
  static constexpr const char* kName = "Relu";
  // NaN passes through (as torch.relu): only a value known to be <= 0 becomes 0.
  template <typename S> S operator()(const S& x) const { return RealPart(x) <= 0 ? S(0) : x; }
};
struct SquareFn {
  static constexpr const char* kName = "Square";
  template <typename S> S operator()(const S& x) const { return x * x; }
};
struct SqrtFn {
  static constexpr const char* kName = "Sqrt";
  template <typename S> S operator()(const S& x) const { using std::sqrt; return sqrt(x); }
};
struct AbsFn {
  static constexpr const char* kName = "Abs";
  template <typename S> S operator()(const S& x) const { return RealPart(x) < 0 ? -x : x; }
};
// s = c tanh(x): the affine coupling's soft clamp as the official FlowCLAS code writes it.
struct SoftClampFn {
  static constexpr const char* kName = "SoftClamp";
  double c;
  template <typename S> S operator()(const S& x) const { using std::tanh; return S(c) * tanh(x); }
};
// s = c tanh(x / c): FrEIA's current clamp (slope 1 at 0).
struct SoftClampScaledFn {
  static constexpr const char* kName = "SoftClampScaled";
  double c;
  template <typename S> S operator()(const S& x) const {
    using std::tanh;
    return S(c) * tanh(x / S(c));
  }
};

// The bare kernel: y[i] = f(x[i]) for any scalar, jets included.
template <typename Fn, typename S>
Tensor<S> Pointwise(const Tensor<S>& x, const Fn& f) {
  auto y = Tensor<S>::Uninitialized(x.shape());
  const S* px = x.data();
  S* py = y.data();
  ParallelFor(
      x.numel(),
      [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) py[i] = f(px[i]);
      },
      kMinParallelEntries);
  return y;
}

// The taped op: one jet evaluation per element gives f(x) and f'(x) together.
template <typename Fn, typename T>
Var<T> Pointwise(const Var<T>& x, const Fn& f) {
  if (!NeedsGrad(x)) return Var<T>(Pointwise(x.value(), f));
  using J = ceres::Jet<T, 1>;
  auto y = Tensor<T>::Uninitialized(x.shape()), dy_dx = Tensor<T>::Uninitialized(x.shape());
  const T* px = x.value().data();
  T* py = y.data();
  T* pd = dy_dx.data();
  ParallelFor(
      x.numel(),
      [&](int64_t begin, int64_t end) {
        for (int64_t i = begin; i < end; ++i) {
          const J r = f(J(px[i], 0));
          py[i] = r.a;
          pd[i] = r.v[0];
        }
      },
      kMinParallelEntries);
  Var<T> out(std::move(y));
  Record(out, [x, dy_dx](const Tensor<T>& g) {
    x.AccumulateGrad(
        BroadcastBinary(g, dy_dx, [](const T& a, const T& b) { return a * b; }, Fn::kName));
  });
  return out;
}

// Named forms, for Var<T> and Tensor<S> alike (X is either).
template <typename X> X Exp(const X& x) { return Pointwise(x, ExpFn{}); }
template <typename X> X Log(const X& x) { return Pointwise(x, LogFn{}); }
template <typename X> X Tanh(const X& x) { return Pointwise(x, TanhFn{}); }
template <typename X> X Sigmoid(const X& x) { return Pointwise(x, SigmoidFn{}); }
template <typename X> X Softplus(const X& x) { return Pointwise(x, SoftplusFn{}); }
template <typename X> X Relu(const X& x) { return Pointwise(x, ReluFn{}); }
template <typename X> X Square(const X& x) { return Pointwise(x, SquareFn{}); }
template <typename X> X Sqrt(const X& x) { return Pointwise(x, SqrtFn{}); }
template <typename X> X Abs(const X& x) { return Pointwise(x, AbsFn{}); }
template <typename X> X SoftClamp(const X& x, double c) { return Pointwise(x, SoftClampFn{c}); }
template <typename X> X SoftClampScaled(const X& x, double c) {
  return Pointwise(x, SoftClampScaledFn{c});
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_POINTWISE_H_
