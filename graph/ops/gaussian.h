#ifndef FLOWCLAS_GRAPH_OPS_GAUSSIAN_H_
#define FLOWCLAS_GRAPH_OPS_GAUSSIAN_H_

// The log-density of a diagonal Gaussian over the channels of every pixel, fused into one op:
//
//   z: B x C x H x W      mu, log_sigma: 1 x C x 1 x 1      y: B x 1 x H x W
//   u = (z - mu) exp(-log_sigma)
//   y[b, 0, h, w] = sum_c ( -u[b, c, h, w]^2 / 2 - log_sigma[c] )     (no -log(2 pi) / 2 term)
//
// Backward, g the cotangent of y (one value per pixel), with s2 = exp(-2 log_sigma):
//   g_z[b, c]    = -g (z - mu_c) s2_c
//   g_mu[c]      =  sum_{b, h, w} g (z - mu_c) s2_c
//   g_log_sigma  =  sum_{b, h, w} g (u^2 - 1)
//
// Composed of separate ops this is six passes over z forward and about ten backward (broadcast
// subtract, exp, multiply, square, scale, subtract, channel sum, and their adjoints); here it is
// one each way. Each pixel adds its channels in channel order (double accumulators for float);
// the parameter gradients add per-image plane sums in image order: no dependence on the thread
// count. GaussianBase (layers/gaussian_base.h) is its user.

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> GaussianLogDensity(const Tensor<S>& z, const Tensor<S>& mu, const Tensor<S>& log_sigma);
template <typename T>
Var<T> GaussianLogDensity(const Var<T>& z, const Var<T>& mu, const Var<T>& log_sigma);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_GAUSSIAN_H_
