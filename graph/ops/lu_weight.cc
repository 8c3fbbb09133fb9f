#include "graph/ops/lu_weight.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <string>

#include "graph/ops/gemm.h"

namespace flowclas {
namespace {

using std::exp;

template <typename S>
using RowMatrix = Eigen::Matrix<S, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

int64_t CheckFactors(const char* op, const Shape& l, const Shape& u, const Shape& log_s,
                     const LuFixedFactors& fixed) {
  if (l.rank() != 2 || l[0] != l[1]) ThrowShapeError(op, "l must be C x C", l);
  const int64_t c = l[0];
  if (u != l) ThrowShapeError(op, "u must be C x C like l", u, l);
  if (log_s.rank() != 1 || log_s[0] != c) ThrowShapeError(op, "log_s must be [C]", log_s, l);
  const std::string why = LuFixedFactorsError(fixed, c);
  if (!why.empty()) ThrowShapeError(op, why, l);
  return c;
}

// U = strictly_upper(u) + diag(sign exp(log_s)), dense C x C.
template <typename S>
Tensor<S> UpperFactor(const Tensor<S>& u, const Tensor<S>& log_s, const LuFixedFactors& fixed) {
  const int64_t c = u.dim(0);
  Tensor<S> U(u.shape());
  for (int64_t i = 0; i < c; ++i) {
    U[i * c + i] = S(static_cast<double>(fixed.sign[i])) * exp(log_s[i]);
    for (int64_t j = i + 1; j < c; ++j) U[i * c + j] = u[i * c + j];
  }
  return U;
}

// L = I + strictly_lower(l), dense C x C.
template <typename S>
Tensor<S> LowerFactor(const Tensor<S>& l) {
  const int64_t c = l.dim(0);
  Tensor<S> L(l.shape());
  for (int64_t i = 0; i < c; ++i) {
    for (int64_t j = 0; j < i; ++j) L[i * c + j] = l[i * c + j];
    L[i * c + i] = S(1);
  }
  return L;
}

template <typename S>
Tensor<S> Product(const Tensor<S>& a, bool ta, const Tensor<S>& b, bool tb) {
  const int64_t c = a.dim(0);
  auto out = Tensor<S>::Uninitialized(a.shape());
  ParallelGemm(ta, tb, c, c, c, a.data(), c, b.data(), c, false, out.data(), c);
  return out;
}

template <typename S>
Tensor<S> Forward(const Tensor<S>& l, const Tensor<S>& u, const Tensor<S>& log_s,
                  const LuFixedFactors& fixed) {
  const int64_t c = CheckFactors("LuWeight", l.shape(), u.shape(), log_s.shape(), fixed);
  const Tensor<S> lu = Product(LowerFactor(l), false, UpperFactor(u, log_s, fixed), false);
  auto w = Tensor<S>::Uninitialized(l.shape());
  for (int64_t i = 0; i < c; ++i)
    std::copy(lu.data() + fixed.perm[i] * c, lu.data() + (fixed.perm[i] + 1) * c, w.data() + i * c);
  return w;
}

template <typename S>
Tensor<S> Inverse(const Tensor<S>& l, const Tensor<S>& u, const Tensor<S>& log_s,
                  const LuFixedFactors& fixed) {
  const int64_t c = CheckFactors("LuWeightInverse", l.shape(), u.shape(), log_s.shape(), fixed);
  // P^T[j, i] = P[i, j] = 1 iff j = perm[i].
  Tensor<S> v(l.shape());
  for (int64_t i = 0; i < c; ++i) v[fixed.perm[i] * c + i] = S(1);
  auto vm = v.Matrix(c, c);
  // The unit-lower view reads only l's strictly lower part: l itself serves as L.
  l.Matrix(c, c).template triangularView<Eigen::UnitLower>().solveInPlace(vm);
  const Tensor<S> U = UpperFactor(u, log_s, fixed);
  U.Matrix(c, c).template triangularView<Eigen::Upper>().solveInPlace(vm);
  return v;
}

// {g_l, g_u, g_log_s} from g_w, the cotangent of W = P L U.
template <typename T>
void FactorGrads(const Var<T>& l, const Var<T>& u, const Var<T>& log_s, const LuFixedFactors& fixed,
                 const Tensor<T>& g_w) {
  const int64_t c = l.shape()[0];
  auto m = Tensor<T>::Uninitialized(g_w.shape());
  for (int64_t i = 0; i < c; ++i)
    std::copy(g_w.data() + i * c, g_w.data() + (i + 1) * c, m.data() + fixed.perm[i] * c);
  const Tensor<T> U = UpperFactor(u.value(), log_s.value(), fixed);
  if (l.requires_grad()) {
    const Tensor<T> mu = Product(m, false, U, true);
    Tensor<T> g_l(l.shape());
    for (int64_t i = 0; i < c; ++i)
      for (int64_t j = 0; j < i; ++j) g_l[i * c + j] = mu[i * c + j];
    l.AccumulateGrad(g_l);
  }
  if (u.requires_grad() || log_s.requires_grad()) {
    const Tensor<T> lm = Product(LowerFactor(l.value()), true, m, false);
    if (u.requires_grad()) {
      Tensor<T> g_u(u.shape());
      for (int64_t i = 0; i < c; ++i)
        for (int64_t j = i + 1; j < c; ++j) g_u[i * c + j] = lm[i * c + j];
      u.AccumulateGrad(g_u);
    }
    if (log_s.requires_grad()) {
      auto g_log_s = Tensor<T>::Uninitialized(log_s.shape());
      for (int64_t i = 0; i < c; ++i) g_log_s[i] = lm[i * c + i] * U[i * c + i];
      log_s.AccumulateGrad(g_log_s);
    }
  }
}

}  // namespace

std::string LuFixedFactorsError(const LuFixedFactors& fixed, int64_t channels) {
  const size_t c = static_cast<size_t>(channels);
  std::vector<bool> seen(c, false);
  bool ok = fixed.perm.size() == c;
  for (size_t i = 0; ok && i < c; ++i) {
    const int64_t p = fixed.perm[i];
    ok = p >= 0 && p < channels && !seen[p];
    if (ok) seen[p] = true;
  }
  if (!ok) return "perm is not a permutation of " + std::to_string(c) + " channels";
  ok = fixed.sign.size() == c;
  for (size_t i = 0; ok && i < c; ++i) ok = fixed.sign[i] == 1 || fixed.sign[i] == -1;
  if (!ok) return "sign is not " + std::to_string(c) + " entries of +1 or -1";
  return "";
}

template <typename S>
Tensor<S> LuWeight(const Tensor<S>& l, const Tensor<S>& u, const Tensor<S>& log_s,
                   const LuFixedFactors& fixed) {
  return Forward(l, u, log_s, fixed);
}

template <typename S>
Tensor<S> LuWeightInverse(const Tensor<S>& l, const Tensor<S>& u, const Tensor<S>& log_s,
                          const LuFixedFactors& fixed) {
  return Inverse(l, u, log_s, fixed);
}

template <typename T>
Var<T> LuWeight(const Var<T>& l, const Var<T>& u, const Var<T>& log_s,
                const LuFixedFactors& fixed) {
  Var<T> w(Forward(l.value(), u.value(), log_s.value(), fixed));
  if (NeedsGrad(l, u, log_s))
    Record(w, [l, u, log_s, fixed](const Tensor<T>& g_w) { FactorGrads(l, u, log_s, fixed, g_w); });
  return w;
}

template <typename T>
Var<T> LuWeightInverse(const Var<T>& l, const Var<T>& u, const Var<T>& log_s,
                       const LuFixedFactors& fixed) {
  Var<T> v(Inverse(l.value(), u.value(), log_s.value(), fixed));
  if (NeedsGrad(l, u, log_s)) {
    const Tensor<T> v_value = v.value();
    Record(v, [l, u, log_s, fixed, v_value](const Tensor<T>& g_v) {
      // g_W = -V^T g_V V^T.
      Tensor<T> g_w = Product(Product(v_value, true, g_v, false), false, v_value, true);
      for (int64_t i = 0; i < g_w.numel(); ++i) g_w[i] = -g_w[i];
      FactorGrads(l, u, log_s, fixed, g_w);
    });
  }
  return v;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)                                                    \
  template Tensor<S> LuWeight(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&,        \
                              const LuFixedFactors&);                                      \
  template Tensor<S> LuWeightInverse(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&, \
                                     const LuFixedFactors&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T)                                                             \
  template Var<T> LuWeight(const Var<T>&, const Var<T>&, const Var<T>&, const LuFixedFactors&); \
  template Var<T> LuWeightInverse(const Var<T>&, const Var<T>&, const Var<T>&,                  \
                                  const LuFixedFactors&);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
