#ifndef FLOWCLAS_GRAPH_OPS_AFFINE_UPDATE_H_
#define FLOWCLAS_GRAPH_OPS_AFFINE_UPDATE_H_

// The affine coupling's update of the second half, fused into one pass (forward and backward).
//
//   x: B x C x H x W, C = C1 + C2       a: B x 2 C2 x H x W, the subnet's coefficients of x1
//   r = a[:, :C2],  t = a[:, C2:]       s = c tanh(r)      [SoftClampKind::kTanh, the official
//   code]
//                                       s = c tanh(r / c)  [SoftClampKind::kTanhScaled, FrEIA]
//   forward:  y = [x1, x2 exp(s) + t]          logdet[b, 0, h, w] =  sum_k s[b, k, h, w]
//   inverse:  y = [x1, (x2 - t) exp(-s)]       logdet[b, 0, h, w] = -sum_k s[b, k, h, w]
//
// Written as separate ops this is a slice, a soft clamp, an exp, a product, a sum, a channel sum
// and a concat: seven passes over the activations forward and as many backward, each with its
// own temporaries. Here it is one pass each way, and the float path evaluates tanh and exp with
// Eigen's vectorised approximations (a few ulp from libm) instead of one libm call per entry.
//
// Backward, with g_y and g_ld the cotangents of y and logdet (either may be absent), forward case:
//   g_x1 = g_y1      g_x2 = g_y2 e      g_t = g_y2      g_r = (g_y2 x2 e + g_ld) ds/dr
// with e = exp(s) and ds/dr = c (1 - tanh^2 r) or 1 - tanh^2 (r / c); the inverse case follows
// the same way with e = exp(-s). s and e are recomputed from a, not stored. The gradient check
// in tests/graph/affine_update_test.cc holds this against jets.
//
// Work is shared out by image and block of pixels; every pixel's log-det adds its channels in
// channel order, so results do not depend on the thread count.

#include <utility>

#include "graph/enum_names.h"
#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

enum class SoftClampKind {
  kTanh,        // s = c tanh(r): the official FlowCLAS code
  kTanhScaled,  // s = c tanh(r / c): current FrEIA
};

template <>
struct EnumNames<SoftClampKind> {
  static constexpr NamedValue<SoftClampKind> kTable[] = {{SoftClampKind::kTanh, "tanh"},
                                                         {SoftClampKind::kTanhScaled, "tanh_scaled"}};
};

// The soft clamp of the log-scale: c and the form (also an affine coupling's options).
struct SoftClampOptions {
  double clamp = 2.0;  // c
  SoftClampKind clamp_kind = SoftClampKind::kTanh;
};

struct AffineUpdateOptions {
  SoftClampOptions soft_clamp;
  bool inverse = false;
};

// {y, logdet}. Throws (naming "AffineUpdate") unless x is 4-D with C >= 2 and a is B x 2 C2 x H x
// W.
template <typename S>
std::pair<Tensor<S>, Tensor<S>> AffineUpdate(const Tensor<S>& x, const Tensor<S>& a,
                                             const AffineUpdateOptions& options);
template <typename T>
std::pair<Var<T>, Var<T>> AffineUpdate(const Var<T>& x, const Var<T>& a,
                                       const AffineUpdateOptions& options);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_AFFINE_UPDATE_H_
