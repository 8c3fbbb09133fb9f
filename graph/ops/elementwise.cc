#include "graph/ops/elementwise.h"

#include "graph/ops/broadcast.h"
#include "graph/ops/pointwise.h"

namespace flowclas {

template <typename S>
Tensor<S> Add(const Tensor<S>& a, const Tensor<S>& b) {
  return BroadcastBinary(a, b, [](const S& x, const S& y) { return x + y; }, "Add");
}
template <typename S>
Tensor<S> Sub(const Tensor<S>& a, const Tensor<S>& b) {
  return BroadcastBinary(a, b, [](const S& x, const S& y) { return x - y; }, "Sub");
}
template <typename S>
Tensor<S> Mul(const Tensor<S>& a, const Tensor<S>& b) {
  return BroadcastBinary(a, b, [](const S& x, const S& y) { return x * y; }, "Mul");
}
template <typename S>
Tensor<S> Div(const Tensor<S>& a, const Tensor<S>& b) {
  return BroadcastBinary(a, b, [](const S& x, const S& y) { return x / y; }, "Div");
}
template <typename S>
Tensor<S> AddScalar(const Tensor<S>& x, double c) {
  return Pointwise(x, [c](const S& v) { return v + S(c); });
}
template <typename S>
Tensor<S> MulScalar(const Tensor<S>& x, double c) {
  return Pointwise(x, [c](const S& v) { return v * S(c); });
}

template <typename T>
Var<T> Add(const Var<T>& a, const Var<T>& b) {
  Var<T> y(Add(a.value(), b.value()));
  if (NeedsGrad(a, b)) {
    Record(y, [a, b](const Tensor<T>& g) {
      if (a.requires_grad()) a.AccumulateGrad(SumToShape(g, a.shape()));
      if (b.requires_grad()) b.AccumulateGrad(SumToShape(g, b.shape()));
    });
  }
  return y;
}

template <typename T>
Var<T> Sub(const Var<T>& a, const Var<T>& b) {
  Var<T> y(Sub(a.value(), b.value()));
  if (NeedsGrad(a, b)) {
    Record(y, [a, b](const Tensor<T>& g) {
      if (a.requires_grad()) a.AccumulateGrad(SumToShape(g, a.shape()));
      if (b.requires_grad()) b.AccumulateGrad(MulScalar(SumToShape(g, b.shape()), -1.0));
    });
  }
  return y;
}

template <typename T>
Var<T> Mul(const Var<T>& a, const Var<T>& b) {
  Var<T> y(Mul(a.value(), b.value()));
  if (NeedsGrad(a, b)) {
    Record(y, [a, b](const Tensor<T>& g) {
      if (a.requires_grad()) a.AccumulateGrad(SumToShape(Mul(g, b.value()), a.shape()));
      if (b.requires_grad()) b.AccumulateGrad(SumToShape(Mul(g, a.value()), b.shape()));
    });
  }
  return y;
}

template <typename T>
Var<T> Div(const Var<T>& a, const Var<T>& b) {
  Var<T> y(Div(a.value(), b.value()));
  if (NeedsGrad(a, b)) {
    const Tensor<T> y_value = y.value();
    Record(y, [a, b, y_value](const Tensor<T>& g) {
      const Tensor<T> g_over_b = Div(g, b.value());
      if (a.requires_grad()) a.AccumulateGrad(SumToShape(g_over_b, a.shape()));
      // d(a/b)/db = -(a/b)/b = -y/b
      if (b.requires_grad())
        b.AccumulateGrad(MulScalar(SumToShape(Mul(g_over_b, y_value), b.shape()), -1.0));
    });
  }
  return y;
}

template <typename T>
Var<T> AddScalar(const Var<T>& x, double c) {
  Var<T> y(AddScalar(x.value(), c));
  if (NeedsGrad(x)) Record(y, [x](const Tensor<T>& g) { x.AccumulateGrad(g); });
  return y;
}

template <typename T>
Var<T> MulScalar(const Var<T>& x, double c) {
  Var<T> y(MulScalar(x.value(), c));
  if (NeedsGrad(x)) Record(y, [x, c](const Tensor<T>& g) { x.AccumulateGrad(MulScalar(g, c)); });
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)                                \
  template Tensor<S> Add(const Tensor<S>&, const Tensor<S>&);          \
  template Tensor<S> Sub(const Tensor<S>&, const Tensor<S>&);          \
  template Tensor<S> Mul(const Tensor<S>&, const Tensor<S>&);          \
  template Tensor<S> Div(const Tensor<S>&, const Tensor<S>&);          \
  template Tensor<S> AddScalar(const Tensor<S>&, double);              \
  template Tensor<S> MulScalar(const Tensor<S>&, double);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T)                           \
  template Var<T> Add(const Var<T>&, const Var<T>&);          \
  template Var<T> Sub(const Var<T>&, const Var<T>&);          \
  template Var<T> Mul(const Var<T>&, const Var<T>&);          \
  template Var<T> Div(const Var<T>&, const Var<T>&);          \
  template Var<T> AddScalar(const Var<T>&, double);           \
  template Var<T> MulScalar(const Var<T>&, double);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
