#ifndef FLOWCLAS_GRAPH_OPS_CHANNEL_AFFINE_H_
#define FLOWCLAS_GRAPH_OPS_CHANNEL_AFFINE_H_

// A per-channel affine map with a log-parameterised scale, fused into one op (Actnorm's map):
//
//   x: B x C x H x W      shift, log_scale: 1 x C x 1 x 1
//   forward:  y = (x - shift) exp(-log_scale)
//   inverse:  y = x exp(log_scale) + shift          (the forward's exact inverse)
//
// Backward, g the cotangent of y, with e = exp(-log_scale) (forward) or exp(log_scale) (inverse):
//   forward:  g_x = g e    g_shift = -e sum g            g_log_scale = -e sum g (x - shift)
//   inverse:  g_x = g e    g_shift =  sum g              g_log_scale =  e sum g x
// the sums over images and pixels, per channel. Composed of separate ops this is a broadcast
// subtract and multiply forward and five passes backward; here it is one pass each way. The
// parameter sums add per-image plane sums in image order: no dependence on the thread count.

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> ChannelAffine(const Tensor<S>& x, const Tensor<S>& shift, const Tensor<S>& log_scale,
                        bool inverse);
template <typename T>
Var<T> ChannelAffine(const Var<T>& x, const Var<T>& shift, const Var<T>& log_scale, bool inverse);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_CHANNEL_AFFINE_H_
