#ifndef FLOWCLAS_GRAPH_OPS_LU_WEIGHT_H_
#define FLOWCLAS_GRAPH_OPS_LU_WEIGHT_H_

// A C x C matrix from its LU factors, and its exact inverse: the weight of Glow's invertible 1x1
// convolution in the LU-decomposed form (Kingma & Dhariwal 2018, section 3.2; layers/invconv.h).
//
//   l, u: C x C     log_s: C     fixed: the permutation perm and the signs sign_c in {-1, +1}
//   L = I + strictly_lower(l)                      unit lower triangular (l's other entries unused)
//   U = strictly_upper(u) + diag(sign * exp(log_s)) upper triangular, |det U| = exp(sum log_s)
//   P[i, j] = 1 iff j = perm[i]                    so (P M)[i, :] = M[perm[i], :]
//
//   LuWeight(l, u, log_s, fixed)        = W    = P L U
//   LuWeightInverse(l, u, log_s, fixed) = W^-1 = U^-1 L^-1 P^T, by two triangular solves
//                                         (L Z = P^T, then U V = Z): exact, no generic inverse
//
// Backward, G the cotangent of W, with M = P^T G (M[perm[i], :] = G[i, :]):
//   g_l     = strictly_lower(M U^T)
//   g_u     = strictly_upper(L^T M)
//   g_log_s = diag(L^T M) * diag(U)        (d U_cc / d log_s_c = U_cc)
// and for V = W^-1 (dV = -V dW V) the same with G = -V^T g_V V^T.
//
// Everything is C x C: a layer builds its weight once per pass (O(C^3)), then applies it to
// every pixel with one GEMM. The products go to Gemm (graph/ops/gemm.h), the triangular solves to
// Eigen. Errors (l or u not C x C, log_s not [C], perm not a permutation of C, a sign not +-1)
// name the op.

#include <cstdint>
#include <string>
#include <vector>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

// The factors that are not learned.
struct LuFixedFactors {
  std::vector<int64_t> perm;  // P[i, perm[i]] = 1
  std::vector<int64_t> sign;  // sign of U_cc
};

// "" when `fixed` fits `channels`, else what is wrong: "perm is not a permutation of 4 channels",
// "sign is not 4 entries of +1 or -1". The ops check with it, and so does a layer loading them.
std::string LuFixedFactorsError(const LuFixedFactors& fixed, int64_t channels);

template <typename S>
Tensor<S> LuWeight(const Tensor<S>& l, const Tensor<S>& u, const Tensor<S>& log_s,
                   const LuFixedFactors& fixed);
template <typename S>
Tensor<S> LuWeightInverse(const Tensor<S>& l, const Tensor<S>& u, const Tensor<S>& log_s,
                          const LuFixedFactors& fixed);

template <typename T>
Var<T> LuWeight(const Var<T>& l, const Var<T>& u, const Var<T>& log_s, const LuFixedFactors& fixed);
template <typename T>
Var<T> LuWeightInverse(const Var<T>& l, const Var<T>& u, const Var<T>& log_s,
                       const LuFixedFactors& fixed);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_LU_WEIGHT_H_
