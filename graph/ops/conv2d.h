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
// The GEMM (graph/ops/gemm.h) is oneDNN (float) or OpenBLAS (double) when installed, Eigen
// otherwise — Eigen always for jets, so jets run the very same code. g_w keeps one partial sum per
// task and adds them in task order: results are bit-identical from run to run for a given thread
// count.
//
// Float convolutions with k > 1 run on oneDNN's convolution primitives instead when the GEMM
// backend is kBlas and oneDNN is loaded (graph/ops/conv2d_onednn.h): Winograd for 3x3 kernels by
// default, where the CPU has it (AVX-512), the direct kernel otherwise. ConvAlgorithm picks; g_x
// is the forward of g with the flipped kernel on the same path.
//
// A bias that is an undefined Var/Tensor (the default) means no bias. Shape errors name "Conv2d".

#include <string>

#include "graph/enum_names.h"
#include "graph/scalar.h"
#include "graph/tape.h"

namespace flowclas {

// How float convolutions with k > 1 run (double and jets: always im2col + GEMM).
//   kWinograd  oneDNN's Winograd F(4x4, 3x3) for 3x3 kernels, its direct kernel for other sizes
//              or on CPUs without the Winograd kernel (the default when oneDNN is loaded);
//   kDirect    oneDNN's direct convolution;
//   kGemm      im2col + GEMM (the default without oneDNN, and what the others fall back to for a
//              shape oneDNN implements no primitive for).
// $FLOWCLAS_CONV=winograd|direct|gemm sets it at start-up; an unknown value is an error naming it.
enum class ConvAlgorithm { kWinograd, kDirect, kGemm };
template <>
struct EnumNames<ConvAlgorithm> {
  static constexpr NamedValue<ConvAlgorithm> kTable[] = {{ConvAlgorithm::kWinograd, "winograd"},
                                                         {ConvAlgorithm::kDirect, "direct"},
                                                         {ConvAlgorithm::kGemm, "gemm"}};
};
ConvAlgorithm ActiveConvAlgorithm();
// Not thread-safe against running convolutions: set it at start-up (or in a test, around one).
void SetConvAlgorithm(ConvAlgorithm algorithm);

// The precision of float convolutions' products (double and jets: always their own).
//   kF32   f32 throughout (the default).
//   kBf16  bf16 inputs (x, w, and g for the weight gradient), f32 accumulation and f32 outputs,
//          on oneDNN's bf16 kernels, every k (1 x 1 included): what the authors' GPU runs do
//          under autocast. Master weights, gradients, AdamW and every other op stay f32. Only
//          where Bf16ConvolutionsSupported(): oneDNN loaded and a CPU with AVX512-BF16 (AMX
//          CPUs have it too), where a bf16 product costs half an f32 one. (The 1 x 1 ones on the
//          bf16 primitives once grew the heap by 1.2 GB a step; the buffer pool,
//          graph/buffer_pool.h, keeps their buffers: docs/performance.md.)
enum class ConvPrecision { kF32, kBf16 };
template <>
struct EnumNames<ConvPrecision> {
  static constexpr NamedValue<ConvPrecision> kTable[] = {{ConvPrecision::kF32, "f32"},
                                                         {ConvPrecision::kBf16, "bf16"}};
};
ConvPrecision ActiveConvPrecision();
// Throws std::invalid_argument for kBf16 where Bf16ConvolutionsSupported() is false.
void SetConvPrecision(ConvPrecision precision);
bool Bf16ConvolutionsSupported();

// What runs a float convolution of this shape now: "onednn <kernel>" (oneDNN's name for
// it, e.g. "onednn jit_wino_4x3:avx512_core") or "[im2col + ]gemm (<GemmBackendName>)".
std::string ConvImplementation(int64_t c_in, int64_t c_out, int k, int64_t height, int64_t width);

class ScopedConvAlgorithm {
 public:
  explicit ScopedConvAlgorithm(ConvAlgorithm a) : saved_(ActiveConvAlgorithm()) {
    SetConvAlgorithm(a);
  }
  ~ScopedConvAlgorithm() { SetConvAlgorithm(saved_); }
  ScopedConvAlgorithm(const ScopedConvAlgorithm&) = delete;
  ScopedConvAlgorithm& operator=(const ScopedConvAlgorithm&) = delete;

 private:
  ConvAlgorithm saved_;
};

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
