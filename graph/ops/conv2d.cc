#include "graph/ops/conv2d.h"

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "graph/aligned_buffer.h"
#include "graph/ops/conv2d_onednn.h"
#include "graph/ops/gemm.h"
#include "graph/parallel.h"

namespace flowclas {
namespace {

ConvAlgorithm DefaultConvAlgorithm() {
  const char* chosen = std::getenv("FLOWCLAS_CONV");
  if (!chosen) return ConvAlgorithm::kWinograd;
  try {
    return ParseEnum<ConvAlgorithm>(chosen);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("$FLOWCLAS_CONV: ") + e.what());
  }
}

std::atomic<int> active_conv_algorithm{-1};  // -1 until first asked
std::atomic<bool> bf16_convolutions{false};

// Whether this float convolution goes to oneDNN's primitives (they fall back when not loaded):
// in bf16 mode every one does; in f32 those with k > 1 unless $FLOWCLAS_CONV=gemm, while a 1 x 1
// convolution stays one f32 GEMM on the NCHW map, with no im2col to save.
template <typename S>
bool UsePrimitives(int64_t k) {
  if (!std::is_same_v<S, float> || ActiveGemmBackend() != GemmBackend::kBlas) return false;
  return bf16_convolutions.load() || (k > 1 && ActiveConvAlgorithm() != ConvAlgorithm::kGemm);
}

// The output rows of every image, cut into tasks: image b, rows [h0, h1). One task per image when
// the batch divides evenly over the threads; otherwise images are split into equal row bands so
// that the task count does (B = 1 on two threads: two half images).
struct Tasks {
  int64_t batch, height, parts;
  int64_t count() const { return batch * parts; }
  void Get(int64_t t, int64_t* b, int64_t* h0, int64_t* h1) const {
    *b = t / parts;
    const int64_t part = t % parts;
    *h0 = height * part / parts;
    *h1 = height * (part + 1) / parts;
  }
};

Tasks MakeTasks(int64_t batch, int64_t height) {
  const int64_t threads = NumThreads();
  int64_t parts = 1;
  while (parts < height && (batch * parts) % threads != 0) ++parts;
  return {batch, height, parts};
}

// A per-thread scratch buffer that keeps its capacity between calls: a fresh multi-megabyte
// allocation per call costs a page fault per 4 KiB, which on a VM is slower than the im2col itself.
// `Slot` tells apart buffers one thread needs at the same time.
enum ScratchSlot { kColumns, kPartials };
template <typename S, ScratchSlot Slot>
S* Scratch(int64_t size) {
  thread_local AlignedBuffer<S> buffer;
  if (static_cast<int64_t>(buffer.size()) < size) buffer.resize(size);
  return buffer.data();
}

// cols[(c k + i) k + j][(h - h0) W + w] = x[c, h + i - p, w + j - p], zero outside the image:
// for each (c, i, j) every output row is one shifted, zero-bordered copy of an input row.
template <typename S>
void Im2col(const S* x, int64_t channels, int64_t height, int64_t width, int k, int64_t h0,
            int64_t h1, S* cols) {
  const int p = k / 2;
  const int64_t n = (h1 - h0) * width;
  for (int64_t c = 0; c < channels; ++c)
    for (int i = 0; i < k; ++i)
      for (int j = 0; j < k; ++j) {
        S* row = cols + ((c * k + i) * k + j) * n;
        const int64_t dj = j - p;
        const int64_t w_lo = std::max<int64_t>(0, -dj), w_hi = std::min(width, width - dj);
        for (int64_t h = h0; h < h1; ++h) {
          S* out = row + (h - h0) * width;
          const int64_t hs = h + i - p;
          if (hs < 0 || hs >= height || w_lo >= w_hi) {
            std::fill(out, out + width, S(0));
            continue;
          }
          const S* in = x + (c * height + hs) * width;
          std::fill(out, out + w_lo, S(0));
          std::copy(in + w_lo + dj, in + w_hi + dj, out + w_lo);
          std::fill(out + w_hi, out + width, S(0));
        }
      }
}

void CheckInput(const Shape& x, const Shape& w) {
  if (x.rank() != 4 || w.rank() != 4)
    ThrowShapeError("Conv2d", "x must be B x Cin x H x W and w Cout x Cin x k x k", x, w);
  if (w[1] != x[1]) ThrowShapeError("Conv2d", "input channels of x and w differ", x, w);
  if (w[2] != w[3] || w[2] % 2 == 0)
    ThrowShapeError("Conv2d", "the kernel must be square with an odd size ('same' padding)", x, w);
}

// y = conv(x, w) (+ bias when defined), shapes already checked.
template <typename S>
Tensor<S> Forward(const Tensor<S>& x, const Tensor<S>& w, const Tensor<S>& bias) {
  const int64_t batch = x.dim(0), c_in = x.dim(1), height = x.dim(2), width = x.dim(3);
  const int64_t c_out = w.dim(0), hw = height * width;
  const int k = static_cast<int>(w.dim(2));
  const int64_t depth = c_in * k * k;  // the GEMM's inner dimension
  // Every entry is written below: by the GEMM (beta = 0), or the bias fill it then adds to.
  auto y = Tensor<S>::Uninitialized(Shape{batch, c_out, height, width});
  if constexpr (std::is_same_v<S, float>)
    if (UsePrimitives<S>(k) &&
        OneDnnConv2dForward(ActiveConvAlgorithm(), bf16_convolutions.load(), x, w, bias, &y))
      return y;
  const Tasks tasks = MakeTasks(batch, height);
  const S* px = x.data();
  const S* pw = w.data();
  S* py = y.data();
  ParallelFor(tasks.count(), [&](int64_t t0, int64_t t1) {
    for (int64_t t = t0; t < t1; ++t) {
      int64_t b, h0, h1;
      tasks.Get(t, &b, &h0, &h1);
      const int64_t n = (h1 - h0) * width;
      S* y_blk = py + b * c_out * hw + h0 * width;  // Cout x n, row stride hw
      if (bias.defined())
        for (int64_t o = 0; o < c_out; ++o) std::fill(y_blk + o * hw, y_blk + o * hw + n, bias[o]);
      const S* x_img = px + b * c_in * hw;
      if (k == 1) {
        Gemm(false, false, c_out, n, c_in, pw, c_in, x_img + h0 * width, hw, bias.defined(), y_blk,
             hw);
      } else {
        S* cols = Scratch<S, kColumns>(depth * n);
        Im2col(x_img, c_in, height, width, k, h0, h1, cols);
        Gemm(false, false, c_out, n, depth, pw, depth, cols, n, bias.defined(), y_blk, hw);
      }
    }
  });
  return y;
}

bool CpuHasAvx512Bf16() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx512bf16");
}

}  // namespace

ConvAlgorithm ActiveConvAlgorithm() {
  int a = active_conv_algorithm.load();
  if (a < 0) {
    active_conv_algorithm.compare_exchange_strong(a, static_cast<int>(DefaultConvAlgorithm()));
    a = active_conv_algorithm.load();
  }
  return static_cast<ConvAlgorithm>(a);
}

void SetConvAlgorithm(ConvAlgorithm algorithm) {
  active_conv_algorithm.store(static_cast<int>(algorithm));
}

ConvPrecision ActiveConvPrecision() {
  return bf16_convolutions.load() ? ConvPrecision::kBf16 : ConvPrecision::kF32;
}

bool Bf16ConvolutionsSupported() {
  // oneDNN loaded (the implementation is "" otherwise) and making a bf16 kernel, on a CPU that
  // runs it natively (not oneDNN's slow emulation).
  static const bool supported =
      CpuHasAvx512Bf16() &&
      OneDnnConv2dImplementation(ConvAlgorithm::kDirect, true, 32, 32, 3, 16, 16).find("bf16") !=
          std::string::npos;
  return supported;
}

void SetConvPrecision(ConvPrecision precision) {
  if (precision == ConvPrecision::kBf16 && !Bf16ConvolutionsSupported())
    throw std::invalid_argument(
        "bf16 convolutions need oneDNN and a CPU with AVX512-BF16 (this one: " +
        std::string(CpuHasAvx512Bf16() ? "has it, but oneDNN is not loaded or has no bf16 kernel"
                                       : "has no AVX512-BF16") +
        ")");
  bf16_convolutions.store(precision == ConvPrecision::kBf16);
}

std::string ConvImplementation(int64_t c_in, int64_t c_out, int k, int64_t height, int64_t width) {
  if (UsePrimitives<float>(k)) {
    const std::string kernel = OneDnnConv2dImplementation(
        ActiveConvAlgorithm(), bf16_convolutions.load(), c_in, c_out, k, height, width);
    if (!kernel.empty()) return "onednn " + kernel;
  }
  return std::string(k == 1 ? "gemm (" : "im2col + gemm (") + GemmBackendName(ActiveGemmBackend()) +
         ")";
}

template <typename S>
Tensor<S> Conv2d(const Tensor<S>& x, const Tensor<S>& w, const Tensor<S>& bias) {
  CheckInput(x.shape(), w.shape());
  if (bias.defined() && (bias.rank() != 1 || bias.dim(0) != w.dim(0)))
    ThrowShapeError("Conv2d", "bias must have Cout entries", w.shape(), bias.shape());
  return Forward(x, w, bias);
}

template <typename S>
Tensor<S> Conv2dInputGrad(const Tensor<S>& g, const Tensor<S>& w) {
  if (g.rank() != 4 || w.rank() != 4 || g.dim(1) != w.dim(0))
    ThrowShapeError("Conv2dInputGrad", "g must be B x Cout x H x W for w Cout x Cin x k x k",
                    g.shape(), w.shape());
  const int64_t c_out = w.dim(0), c_in = w.dim(1), k = w.dim(2);
  // w_flip[c, o, k-1-i, k-1-j] = w[o, c, i, j]: within one k x k kernel, entry e goes to kk-1-e.
  auto w_flip = Tensor<S>::Uninitialized(Shape{c_in, c_out, k, k});
  const int64_t kk = k * k;
  for (int64_t o = 0; o < c_out; ++o)
    for (int64_t c = 0; c < c_in; ++c) {
      const S* src = w.data() + (o * c_in + c) * kk;
      S* dst = w_flip.data() + (c * c_out + o) * kk;
      for (int64_t e = 0; e < kk; ++e) dst[kk - 1 - e] = src[e];
    }
  CheckInput(g.shape(), w_flip.shape());
  return Forward(g, w_flip, Tensor<S>());
}

template <typename S>
Tensor<S> Conv2dWeightGrad(const Tensor<S>& x, const Tensor<S>& g, int k) {
  if (x.rank() != 4 || g.rank() != 4 || x.dim(0) != g.dim(0) || x.dim(2) != g.dim(2) ||
      x.dim(3) != g.dim(3) || k % 2 == 0)
    ThrowShapeError("Conv2dWeightGrad", "x and g must be B x C x H x W of one B, H, W (odd k)",
                    x.shape(), g.shape());
  const int64_t c_in = x.dim(1), height = x.dim(2), width = x.dim(3), hw = height * width;
  const int64_t c_out = g.dim(1), depth = c_in * k * k, size = c_out * depth;
  const Tasks tasks = MakeTasks(x.dim(0), height);
  auto g_w = Tensor<S>::Uninitialized(Shape{c_out, c_in, k, k});
  if constexpr (std::is_same_v<S, float>)
    if (UsePrimitives<S>(k) &&
        OneDnnConv2dWeightGrad(ActiveConvAlgorithm(), bf16_convolutions.load(), x, g, &g_w))
      return g_w;
  // One partial sum per task, added in task order afterwards (task 0 writes the result itself).
  S* partials = Scratch<S, kPartials>((tasks.count() - 1) * size);
  const S* px = x.data();
  const S* pg = g.data();
  ParallelFor(tasks.count(), [&](int64_t t0, int64_t t1) {
    for (int64_t t = t0; t < t1; ++t) {
      int64_t b, h0, h1;
      tasks.Get(t, &b, &h0, &h1);
      const int64_t n = (h1 - h0) * width;
      S* out = t == 0 ? g_w.data() : partials + (t - 1) * size;
      const S* g_blk = pg + b * c_out * hw + h0 * width;  // Cout x n, row stride hw
      const S* x_img = px + b * c_in * hw;
      if (k == 1) {
        Gemm(false, true, c_out, c_in, n, g_blk, hw, x_img + h0 * width, hw, false, out, c_in);
      } else {
        S* cols = Scratch<S, kColumns>(depth * n);
        Im2col(x_img, c_in, height, width, k, h0, h1, cols);
        Gemm(false, true, c_out, depth, n, g_blk, hw, cols, n, false, out, depth);
      }
    }
  });
  S* pw = g_w.data();
  for (int64_t t = 1; t < tasks.count(); ++t) {
    const S* part = partials + (t - 1) * size;
    for (int64_t e = 0; e < size; ++e) pw[e] += part[e];
  }
  return g_w;
}

template <typename S>
Tensor<S> Conv2dBiasGrad(const Tensor<S>& g) {
  if (g.rank() != 4) ThrowShapeError("Conv2dBiasGrad", "g must be B x Cout x H x W", g.shape());
  const int64_t batch = g.dim(0), c_out = g.dim(1), hw = g.dim(2) * g.dim(3);
  Tensor<S> g_bias(Shape{c_out});
  const S* pg = g.data();
  // Channels are shared out, each summed over the batch in order: the same for any thread count.
  ParallelFor(
      c_out,
      [&](int64_t o0, int64_t o1) {
        for (int64_t o = o0; o < o1; ++o)
          for (int64_t b = 0; b < batch; ++b) {
            const S* row = pg + (b * c_out + o) * hw;
            S s(0);
            for (int64_t e = 0; e < hw; ++e) s += row[e];
            g_bias[o] += s;
          }
      },
      MinChunkRows(batch * hw));
  return g_bias;
}

template <typename T>
Var<T> Conv2d(const Var<T>& x, const Var<T>& w, const Var<T>& bias) {
  Var<T> y(Conv2d(x.value(), w.value(), bias.defined() ? bias.value() : Tensor<T>()));
  if (NeedsGrad(x, w, bias)) {
    Record(y, [x, w, bias](const Tensor<T>& g) {
      if (x.requires_grad()) x.AccumulateGrad(Conv2dInputGrad(g, w.value()));
      if (w.requires_grad())
        w.AccumulateGrad(Conv2dWeightGrad(x.value(), g, static_cast<int>(w.value().dim(2))));
      if (bias.requires_grad()) bias.AccumulateGrad(Conv2dBiasGrad(g));
    });
  }
  return y;
}

#define FLOWCLAS_INSTANTIATE_KERNELS(S)                                            \
  template Tensor<S> Conv2d(const Tensor<S>&, const Tensor<S>&, const Tensor<S>&); \
  template Tensor<S> Conv2dInputGrad(const Tensor<S>&, const Tensor<S>&);          \
  template Tensor<S> Conv2dWeightGrad(const Tensor<S>&, const Tensor<S>&, int);    \
  template Tensor<S> Conv2dBiasGrad(const Tensor<S>&);
FLOWCLAS_FOR_EACH_SCALAR(FLOWCLAS_INSTANTIATE_KERNELS)
#define FLOWCLAS_INSTANTIATE_OPS(T) \
  template Var<T> Conv2d(const Var<T>&, const Var<T>&, const Var<T>&);
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE_OPS)

}  // namespace flowclas
