#ifndef FLOWCLAS_GRAPH_OPS_NORM_LAYERS_H_
#define FLOWCLAS_GRAPH_OPS_NORM_LAYERS_H_

// Normalisation layers: standardise x over a set of entries, then a per-channel affine map.
//
//   xhat = (x - mu) * r,   r = 1 / sqrt(var + eps),   y = xhat * weight[c] + bias[c]
//
// with mu and var the mean and the biased variance (divisor M) over each set S of M entries:
//
//   ChannelLayerNorm  S = all channels of one pixel (n, h, w)          M = C
//                     (= torch nn.LayerNorm(C) on the NHWC permutation: FlowCLAS' input norm)
//   GroupNorm         S = the C/G channels of group g and all pixels of sample n
//                     M = (C/G) H W    (groups = 1: the residual subnet's GroupNorm(1, C))
//   BatchNorm         S = channel c over the whole batch (n, h, w)     M = N H W
//                     training: batch statistics, and the running averages are updated;
//                     inference: mu, var are the running averages (constants)
//
// Shapes: x is [N, C, ...] (NCHW, or N x C for ChannelLayerNorm and BatchNorm1d-style use);
// weight and bias are [C]; y has x's shape. Gradients, with g_xhat = g * weight[c] and the means
// taken over the entry's set S:
//
//   g_x      = r * (g_xhat - mean_S(g_xhat) - xhat * mean_S(g_xhat * xhat))
//              (BatchNorm in inference: g_x = r * g_xhat)
//   g_weight = sum_{n,h,w} g * xhat       g_bias = sum_{n,h,w} g
//
// Mean and variance are computed in two passes (mean first, then mean of squared deviations),
// in double for float inputs. The backward saves only the per-set mu and r: x is kept alive by its
// own Var, and xhat is recomputed.

#include <cstdint>
#include <functional>

#include "graph/ops/axis_util.h"
#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

// BatchNorm's running statistics, owned by the layer (not the graph) and updated in place by
// every training-mode call, exactly as torch.nn.BatchNorm2d does:
//   running_mean = (1 - momentum) running_mean + momentum mu
//   running_var  = (1 - momentum) running_var  + momentum var * M / (M - 1)   (unbiased)
//   num_batches_tracked += 1
template <typename T>
struct BatchNormState {
  BatchNormState() = default;
  // Fresh statistics for `channels` channels: mean 0, variance 1 (PyTorch's initial values).
  explicit BatchNormState(int64_t channels)
      : running_mean(Shape{channels}, T(0)), running_var(Shape{channels}, T(1)) {}
  Tensor<T> running_mean;  // [C]
  Tensor<T> running_var;   // [C]
  int64_t num_batches_tracked = 0;
};

// Synchronised BatchNorm (data-parallel training over several processes): `sum` adds a buffer of
// doubles element-wise over the processes, in place (dist::ProcessGroup::AllreduceSum). With it,
// a training-mode call computes the statistics over the global batch — M, the per-channel sum,
// then the sum of squared deviations from the global mean, each summed over the processes — and
// its backward sums s1 = sum g_xhat and s2 = sum g_xhat * xhat over the processes before forming
// g_x, so the gradient is the one a single process with the whole batch computes (g_weight and
// g_bias stay local: the training loop sums every parameter's gradient). Every process must make
// the same calls in the same order. Float and double only.
using CrossProcessSum = std::function<void(double* data, int64_t n)>;

struct BatchNormOptions {
  bool training = true;   // batch statistics (and running-average updates) or running averages
  double momentum = 0.1;  // weight of the new batch in the running averages
  double eps = 1e-5;
  const CrossProcessSum* sync = nullptr;  // set: synchronised over the processes (above)
};

template <typename S>
Tensor<S> ChannelLayerNorm(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                           double eps = 1e-5);
// LayerNorm over each row of a rows x d matrix held in memory the caller owns (a transformer's
// token rows, which live in scratch buffers rather than Tensors): ChannelLayerNorm of the matrix
// as an [rows, d] tensor, by the same recipe (two passes, sums in double for float), equal to it
// up to rounding: a row's sums are vectorised (LaneSum's order, fixed by d) rather than taken in
// channel order. weight and bias hold d entries; y may be x.
template <typename S>
void LayerNormRows(const S* x, int64_t rows, int64_t d, const S* weight, const S* bias, double eps,
                   S* y);
template <typename S>
Tensor<S> GroupNorm(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                    int groups = 1, double eps = 1e-5);
// Relu(GroupNorm(x)) in one pass each way (the residual subnet's norm -> ReLU pairs): the ReLU's
// mask is recomputed in the backward from x and the statistics, so neither the normalised
// tensor nor the mask is stored.
template <typename S>
Tensor<S> GroupNormRelu(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                        int groups = 1, double eps = 1e-5);
// `state` may be null in training mode (no running averages are kept: PyTorch's
// track_running_stats=False); inference mode needs it. Jets update it with their real parts.
template <typename S>
Tensor<S> BatchNorm(const Tensor<S>& x, const Tensor<S>& weight, const Tensor<S>& bias,
                    BatchNormState<RealScalar<S>>* state, const BatchNormOptions& options = {});

template <typename T>
Var<T> ChannelLayerNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias,
                        double eps = 1e-5);
template <typename T>
Var<T> GroupNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int groups = 1,
                 double eps = 1e-5);
template <typename T>
Var<T> GroupNormRelu(const Var<T>& x, const Var<T>& weight, const Var<T>& bias, int groups = 1,
                     double eps = 1e-5);
// (RealScalar<T> is T itself; spelling it so keeps `state` out of template deduction, so that
// nullptr can be passed.)
template <typename T>
Var<T> BatchNorm(const Var<T>& x, const Var<T>& weight, const Var<T>& bias,
                 BatchNormState<RealScalar<T>>* state, const BatchNormOptions& options = {});

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_NORM_LAYERS_H_
