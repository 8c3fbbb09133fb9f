#include "graph/ops/matmul.h"

#include <string>

#include "graph/ops/gemm.h"

namespace flowclas {
namespace {

// c (m x n, fresh) = op(a) op(b) for 2-D row-major tensors, transposes as Gemm flags.
template <typename S>
Tensor<S> Product(const Tensor<S>& a, bool ta, const Tensor<S>& b, bool tb) {
  const int64_t m = ta ? a.dim(1) : a.dim(0), k = ta ? a.dim(0) : a.dim(1);
  const int64_t n = tb ? b.dim(0) : b.dim(1);
  Tensor<S> c(Shape{m, n});
  ParallelGemm(ta, tb, m, n, k, a.data(), a.dim(1), b.data(), b.dim(1), false, c.data(), n);
  return c;
}

}  // namespace

template <typename S>
Tensor<S> MatMul(const Tensor<S>& a, const Tensor<S>& b, bool transpose_a, bool transpose_b) {
  if (a.rank() != 2 || b.rank() != 2)
    ThrowShapeError("MatMul", "operands must be 2-D", a.shape(), b.shape());
  const int64_t k_a = transpose_a ? a.dim(0) : a.dim(1);
  const int64_t k_b = transpose_b ? b.dim(1) : b.dim(0);
  if (k_a != k_b)
    ThrowShapeError("MatMul",
                    std::string("inner dimensions differ") +
                        (transpose_a ? " (a transposed)" : "") +
                        (transpose_b ? " (b transposed)" : ""),
                    a.shape(), b.shape());
  return Product(a, transpose_a, b, transpose_b);
}

template <typename T>
Var<T> MatMul(const Var<T>& a, const Var<T>& b, bool transpose_a, bool transpose_b) {
  Var<T> y(MatMul(a.value(), b.value(), transpose_a, transpose_b));
  if (NeedsGrad(a, b)) {
    Record(y, [a, b, transpose_a, transpose_b](const Tensor<T>& g) {
      if (a.requires_grad())
        a.AccumulateGrad(transpose_a ? Product(b.value(), transpose_b, g, true)      // op(b) g^T
                                     : Product(g, false, b.value(), !transpose_b));  // g op(b)^T
      if (b.requires_grad())
        b.AccumulateGrad(transpose_b ? Product(g, true, a.value(), transpose_a)      // g^T op(a)
                                     : Product(a.value(), !transpose_a, g, false));  // op(a)^T g
    });
  }
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S) \
  template Tensor<S> MatMul(const Tensor<S>&, const Tensor<S>&, bool, bool);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T) \
  template Var<T> MatMul(const Var<T>&, const Var<T>&, bool, bool);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
