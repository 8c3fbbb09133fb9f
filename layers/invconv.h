#ifndef FLOWCLAS_LAYERS_INVCONV_H_
#define FLOWCLAS_LAYERS_INVCONV_H_

// Glow's invertible 1x1 convolution in its LU-decomposed form (Kingma & Dhariwal 2018, section
// 3.2; openai/glow model.py, invertible_1x1_conv, the "LU-decomposed version").
//
//   W = P L U (C x C)    L = I + strictly_lower(l)    U = strictly_upper(u) + diag(sign exp(log_s))
//   learned: l, u (C x C; only their strict triangles are used) and log_s (C)
//   fixed:   P (a permutation, perm) and sign (+-1 per channel), saved as extra state
// graph/ops/lu_weight.h builds W and W^-1 = U^-1 L^-1 P^T with their gradients.
//
// Glow applies W as tf.nn.conv2d(z, reshape(W, [1, 1, C, C])) on NHWC maps: an HWIO kernel, so
// at every pixel
//   y[:, o] = sum_i W[i, o] x[:, i]        i.e. y = W^T x, a 1x1 Conv2d with kernel W^T
//   x[:, i] = sum_o W^-1[o, i] y[:, o]     the inverse, kernel W^-T
// and this layer does exactly that (tests/reference/make_invconv_fixtures.py checks it against
// Glow's computation). Log-det per pixel: sum_c log_s_c (log|det W| = log|det U|); the inverse's
// is its negative. W is built once per pass (O(C^3)); its application is one GEMM over B*H*W
// pixels (Conv2d's k = 1 path).
//
// Initialisation, as Glow's: W0 = Q of the QR decomposition of a C x C matrix of N(0, 1) draws
// (std::normal_distribution<double> on the flow's rng, row by row), then W0's LU with partial
// pivoting W0 = P L U gives perm, l, u, sign = sign(diag U) and log_s = log|diag U|. W0 is
// orthogonal: |det W0| = 1, log_s sums to 0. (Glow rounds Q to float32 before its LU; here the
// whole init runs in double and the parameters are then rounded to T.) Glow also computes W and
// W^-1 in float64 and casts them to float32; here they are computed in T.

#include <cstdint>
#include <random>
#include <string>

#include "graph/ops/lu_weight.h"
#include "layers/flow_layer.h"

namespace flowclas {

template <typename T>
class InvConv : public FlowLayerBase<InvConv<T>, T> {
 public:
  // Throws std::invalid_argument for channels < 1.
  InvConv(int64_t channels, std::mt19937_64* rng);

  std::string Name() const override { return "InvConv"; }
  const LuFixedFactors& fixed_factors() const { return fixed_; }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 protected:
  void SaveExtraState(Archive* archive, const std::string& prefix) const override;
  void LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) override;

 private:
  int64_t channels_;
  LuFixedFactors fixed_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_INVCONV_H_
