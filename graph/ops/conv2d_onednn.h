#ifndef FLOWCLAS_GRAPH_OPS_CONV2D_ONEDNN_H_
#define FLOWCLAS_GRAPH_OPS_CONV2D_ONEDNN_H_

// Float convolutions (kernel k > 1) on oneDNN's convolution primitives, for Conv2d
// (graph/ops/conv2d.h), which calls these when its algorithm is kWinograd or kDirect. Internal to
// graph/ops.
//
// What runs:
//   kWinograd  k = 3: Winograd F(4x4, 3x3), oneDNN's "jit_wino_4x3" (AVX-512 only in 2.6): 36
//              products for 16 outputs instead of 144, about 2.2x less time than the direct
//              kernel at C/2 = 128 here (docs/performance.md). Its error is the transforms'
//              rounding: within 1e-4 of the largest output (1.1e-6 to 1.6e-6 measured, direct
//              3.6e-7 to 5e-7) in tests/graph/conv2d_test.cc.
//              Other k, or a CPU without it: the direct kernel.
//   kDirect    oneDNN's direct JIT convolution ("jit:avx512_core", "jit:avx2", ...).
//   bf16       (either algorithm, any k, ConvPrecision kBf16) the direct kernel with bf16 inputs
//              (x, w; g for the weight gradient), f32 accumulation and f32 outputs: the input
//              reorders round to bf16 ("jit:avx512_core_bf16" where the CPU has AVX512-BF16; Conv2d
//              asks only there, graph/ops/conv2d.h). Each product rounds its inputs to 8 bits of
//              mantissa: 2e-3 to 3e-3 of the largest output (tests/graph/conv2d_test.cc).
// Both return false when oneDNN is not loaded or implements no primitive for the shape; Conv2d
// then runs im2col + GEMM. In f32, 1 x 1 convolutions do not come here: they are one GEMM on the
// NCHW map already, within 10 % of oneDNN's 1x1 kernel (docs/performance.md); in bf16 they do.
//
// Layout: tensors stay NCHW; each task reorders its image into the primitive's blocked layout
// (nChw16c on AVX-512) in a per-thread buffer, runs the primitive, and reorders the result back
// into its channels of the output. The weights are reordered once per call, before the tasks.
//
// Tasks, and why the thread count changes no bit: the work is cut into (image, output channels)
// tasks by the SHAPE alone: whole images when the batch has at least 2; one image (scoring) in
// two halves of its output channels, split on a multiple of 16 (none below 32 channels). Each
// task is one single-threaded primitive call on one thread, so its bits do not depend on which
// thread runs it or how many there are; in the weight gradient image 0's tasks write their rows of
// g_w and every other image a partial sum, added in image order afterwards. The price of that
// promise: one image uses at most two threads' worth of convolution on any machine. Halves of the
// output channels ran 15-22 % faster than halves of the rows (which need halo rows and cut
// Winograd's tiles; C = 128 and 384, docs/performance.md).
//
// Primitives are created once per shape and kept for the process's life (a few per layer
// shape), with user-managed scratchpads, so any thread may run any of them.

#include <string>

#include "graph/tensor.h"

namespace flowclas {

enum class ConvAlgorithm;

// oneDNN's name for the kernel that runs a forward of this shape ("jit_wino_4x3:avx512_core"), or
// "" when none would (Conv2d then runs im2col + GEMM).
std::string OneDnnConv2dImplementation(ConvAlgorithm algorithm, bool bf16, int64_t c_in,
                                       int64_t c_out, int64_t k, int64_t height, int64_t width);
// y = conv(x, w) (+ bias when defined), into y (B x Cout x H x W, allocated by the caller).
bool OneDnnConv2dForward(ConvAlgorithm algorithm, bool bf16, const Tensor<float>& x,
                         const Tensor<float>& w, const Tensor<float>& bias, Tensor<float>* y);
// g_w = sum over the batch of the correlation of x with g (Cout x Cin x k x k, allocated).
bool OneDnnConv2dWeightGrad(ConvAlgorithm algorithm, bool bf16, const Tensor<float>& x,
                            const Tensor<float>& g, Tensor<float>* g_w);

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_OPS_CONV2D_ONEDNN_H_
