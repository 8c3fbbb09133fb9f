#ifndef FLOWCLAS_GRAPH_OPS_CONV2D_H_
#define FLOWCLAS_GRAPH_OPS_CONV2D_H_

// 2-D convolution (cross-correlation, as every deep-learning library defines it), NCHW, stride 1,
// 'same' zero padding p = (k - 1) / 2 for an odd square kernel k:
//
//   y[b, o, h, w] = bias[o] + sum_{c, i, j} w[o, c, i, j] x[b, c, h + i - p, w + j - p]
//
//   x: B x Cin x H x W      w: Cout x Cin x k x k      bias: Cout (optional)     y: B x Cout x H x
//   W
//
//   g_x    = Conv2d(g, w~)   with w~[c, o, i, j] = w[o, c, k-1-i, k-1-j] (the 'same' conv of g
//                            with the kernel flipped and its channel axes swapped)
//   g_w    = sum_b g_b im2col(x_b)^T          (g_b: Cout x HW, im2col(x_b): Cin k k x HW)
//   g_bias = sum_{b, h, w} g[b, :, h, w]
//
// How it runs. The image is cut into tasks of whole output rows (one image per task when the batch
// divides evenly over the threads), spread over ParallelFor (graph/parallel.h). Per task:
//   k = 1   y_blk = w (Cout x Cin) @ x_blk (Cin x n): the feature map already is the GEMM operand,
//           no copy at all;
//   k > 1   im2col: the k*k shifted copies of the block's input rows, Cin k k x n, in a reused
//           per-thread buffer, then y_blk = w (Cout x Cin k k) @ cols.
// The GEMM (graph/ops/gemm.h) is oneDNN (float) or OpenBLAS (double) when installed, Eigen otherwise —
// Eigen always for jets, so jets run the very same code. g_w keeps one partial sum per task and
// adds them in task order: results are bit-identical from run to run for a given thread count.
//
// A bias that is an undefined Var/Tensor (the default) means no bias. Shape errors name "Conv2d".

#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

template <typename S>
Tensor<S> Conv2d(const Tensor<S>& x, const Tensor<S>& w, const Tensor<S>& bias = Tensor<S>());
template <typename T>
Var<T> Conv2d(const Var<T>& x, const Var<T>& w, const Var<T>& bias = Var<T>());

// The backward kernels the taped op calls, usable on their own (by a layer that rebuilds its
// input instead of storing it, say).
//   Conv2dInputGrad(g, w)        = g_x
//   Conv2dWeightGrad(x, g, k)    = g_w (Cout x Cin x k x k)
//   Conv2dBiasGrad(g)            = g_bias (Cout)
template <typename S>
Tensor<S> Conv2dInputGrad(const Tensor<S>& g, const Tensor<S>& w);
template <typename S>
Tensor<S> Conv2dWeightGrad(const Tensor<S>& x, const Tensor<S>& g, int k);
template <typename S>
Tensor<S> Conv2dBiasGrad(const Tensor<S>& g);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_CONV2D_H_
