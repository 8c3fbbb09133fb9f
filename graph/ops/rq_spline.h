#ifndef FLOWCLAS_GRAPH_OPS_RQ_SPLINE_H_
#define FLOWCLAS_GRAPH_OPS_RQ_SPLINE_H_

// The monotonic rational-quadratic spline of Neural Spline Flows (Durkan et al. 2019, eqs. 4-8)
// with linear tails, element by element, as nflows computes it
// (nflows/transforms/splines/rational_quadratic.py, unconstrained_rational_quadratic_spline with
// tails="linear" and rational_quadratic_spline).
//
//   x:       B x C x H x W         every element transformed on its own
//   params:  B x C (3K-1) x H x W  element (b, c, h, w)'s 3K - 1 values at channels
//                                  c (3K-1) + 0 .. 3K-2: K width logits u^w, K height logits u^h,
//                                  K - 1 inner derivative values u^d (nflows' coupling reshapes
//                                  B x C (3K-1) x H x W to B x C x H x W x 3K-1 the same way)
//   y:       B x C x H x W         logdet: B x 1 x H x W, summed over c in channel order
//
// Outside [-B, B] the map is the identity with log-det 0 (the linear tails). Inside, with
// K bins of widths and heights from softmaxes (min_w, min_h: the least width / height fraction),
//   w_k = min_w + (1 - min_w K) softmax_k(u^w / tau)      x_0 = -B, x_j = -B + 2B sum_{i<j} w_i,
//   h_k = min_h + (1 - min_h K) softmax_k(u^h / tau)      x_K = B (exactly); y_j the same from h
//   d_j = min_d + softplus(u^d_{j-1})   at the inner knots j = 1..K-1,   d_0 = d_K = 1
// (nflows pads u^d with log(e^(1 - min_d) - 1) at both ends, whose min_d + softplus is 1: the
// spline's slope meets the tails' slope). tau is 1 for the bare spline; nflows' coupling divides
// the width and height logits by sqrt(hidden features of its subnet) (layers/spline_coupling.h).
//
// x falls in bin k = #{ j in 1..K-1 : x >= x_j } (nflows' searchsorted: x = B lands in the last
// bin). With xi = (x - x_k) / (x_{k+1} - x_k), s_k = (y_{k+1} - y_k) / (x_{k+1} - x_k),
//   y     = y_k + (y_{k+1} - y_k) [s_k xi^2 + d_k xi (1 - xi)] / D,
//   D     = s_k + (d_k + d_{k+1} - 2 s_k) xi (1 - xi),
//   dy/dx = s_k^2 [d_{k+1} xi^2 + 2 s_k xi (1 - xi) + d_k (1 - xi)^2] / D^2,
// and logdet = log dy/dx. The inverse finds the bin of y among the y_j and solves the quadratic
// a xi^2 + b xi + c = 0 of the bin for its root in [0, 1] in the form that does not cancel,
//   xi = 2c / (-b - sqrt(b^2 - 4ac)),     x = x_k + xi (x_{k+1} - x_k),
// with logdet = -log dy/dx at that xi: exactly the negative of the forward's at x.
//
// Gradients (hand-written, recomputing every intermediate from x and params, nothing stored):
//   g_x      = g_y dy/dx + g_ld d(log dy/dx)/dx        (forward; the inverse differentiates its
//                                                        root formula the same way); g_y outside
//   g_params = through the element's bin only: its knots and size to the widths' and heights'
//              softmaxes (every logit of the channel), its two derivatives through softplus'
//              derivative (the logistic) to at most two u^d; zero outside [-B, B]
// The knots x_0, x_K and the end derivatives are constants, as in nflows, which overwrites them.
//
// Each element is computed on its own (its log-det adds to its pixel's in channel order), work is
// shared out by image and block of pixels (graph/parallel.h), so results do not depend on the
// thread count. Within a block the softmaxes run one channel at a time over all the block's
// pixels (float: Eigen's vectorised exp).
//
// Where this differs from a torch run of nflows: softplus here is the exact log(1 + e^u)
// (graph/ops/pointwise.h), where torch's F.softplus returns u itself above u = 20 (a difference
// below 2e-9 there); and the inverse takes a discriminant that rounding left below 0 as 0 (nflows
// asserts) and clamps a root that rounding left outside [0, 1] into the bin (nflows would return
// NaN log-dets there). Only float, with bins of extreme sizes, gets there: of 2^20 float
// inverses with logits of standard deviation 6, 6 roots fell outside [0, 1]; none at 3.

#include <string>
#include <utility>

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

struct RQSplineOptions {
  int64_t bins = 8;             // K
  double bound = 3;             // B: the spline maps [-B, B] onto itself
  double min_bin_width = 1e-3;  // nflows' DEFAULT_MIN_BIN_WIDTH / HEIGHT / DERIVATIVE
  double min_bin_height = 1e-3;
  double min_derivative = 1e-3;
  double temperature = 1;  // tau: the width and height logits are divided by it
};

// "" when the options define a spline, else why not, e.g. "option bins: must be >= 1, got 0".
// Besides the signs: min_bin_width K <= 1 and min_bin_height K <= 1 (nflows' checks), and
// min_derivative < 1 (else the end derivatives could not be 1).
std::string RQSplineOptionsError(const RQSplineOptions& options);

// The number of parameter values per transformed element: 3K - 1.
inline int64_t RQSplineParamsPerElement(int64_t bins) { return 3 * bins - 1; }

// {y, logdet}. Throws std::invalid_argument (naming "RationalQuadraticSpline") on bad options or
// unless x is 4-D and params is B x C (3K - 1) x H x W.
template <typename S>
std::pair<Tensor<S>, Tensor<S>> RationalQuadraticSpline(const Tensor<S>& x, const Tensor<S>& params,
                                                        const RQSplineOptions& options,
                                                        bool inverse);
template <typename T>
std::pair<Var<T>, Var<T>> RationalQuadraticSpline(const Var<T>& x, const Var<T>& params,
                                                  const RQSplineOptions& options, bool inverse);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_RQ_SPLINE_H_
