// Conv2d at FlowCLAS sizes: batch B (4: a training step's half batch; 1: scoring one image),
// 32 x 64 feature maps, C -> C channels, 3x3 and 1x1 kernels, forward alone and forward + backward
// (g_x and g_w, no bias: the residual subnet's convs), on each path (graph/ops/conv2d.h): 0 oneDNN
// Winograd, 1 oneDNN direct, 2 im2col + GEMM (oneDNN's sgemm), 3 the Eigen reference (1x1
// kernels are one GEMM on every path but 3). The GFLOP/s counter counts 2 B H W Cout Cin k^2 per
// product (the direct algorithm's arithmetic, also for Winograd): one for the forward, three for
// forward + backward.
//
//   build-*/bench/conv2d_bench --benchmark_filter='Conv3x3FwdBwd/C:128/B:4'
// bench/compare_ops.py runs this next to the same ops in PyTorch.

#include <benchmark/benchmark.h>

#include "graph/ops/conv2d.h"
#include "graph/ops/gemm.h"
#include "graph/parallel.h"

namespace flowclas {
namespace {

constexpr int64_t kHeight = 32, kWidth = 64;

Tensor<float> Filled(const Shape& shape, float scale) {
  Tensor<float> t(shape);
  // A cheap deterministic pattern; the values do not matter for timing, only that they are finite.
  for (int64_t i = 0; i < t.numel(); ++i)
    t[i] = scale * static_cast<float>((i * 7919) % 2001 - 1000) / 1000.f;
  return t;
}

void RunConv(benchmark::State& state, int k, bool backward) {
  const int64_t c = state.range(0), kBatch = state.range(1);
  const int path = static_cast<int>(state.range(2));
  const bool blas = path != 3;
  if (blas && !BlasAvailable()) {
    state.SkipWithError("built without oneDNN or OpenBLAS");
    return;
  }
  ScopedGemmBackend backend(blas ? GemmBackend::kBlas : GemmBackend::kEigen);
  ScopedConvAlgorithm algorithm(blas ? static_cast<ConvAlgorithm>(path) : ConvAlgorithm::kGemm);
  const Var<float> x(Filled(Shape{kBatch, c, kHeight, kWidth}, 1.f), /*requires_grad=*/true);
  const Var<float> w = Var<float>::Parameter(Filled(Shape{c, c, k, k}, 0.05f));
  const Tensor<float> seed = Filled(Shape{kBatch, c, kHeight, kWidth}, 1.f);
  auto step = [&] {
    if (backward) {
      Var<float> y = Conv2d(x, w);
      Backward(y, seed);
      benchmark::DoNotOptimize(w.grad().data());
      x.ZeroGrad();
      w.ZeroGrad();
    } else {
      NoGradScope no_grad;
      Var<float> y = Conv2d(x, w);
      benchmark::DoNotOptimize(y.value().data());
    }
  };
  step();  // warm-up: grows the per-thread buffers, loads the library, creates the primitives
  for (auto _ : state) step();
  const double flops = 2.0 * kBatch * kHeight * kWidth * c * c * k * k * (backward ? 3 : 1);
  state.counters["GFLOP/s"] =
      benchmark::Counter(flops * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = NumThreads();
  state.SetLabel(blas ? NameOf(ActiveConvAlgorithm()) : "eigen");
}

void BM_Conv3x3Fwd(benchmark::State& state) { RunConv(state, 3, false); }
void BM_Conv3x3FwdBwd(benchmark::State& state) { RunConv(state, 3, true); }
void BM_Conv1x1Fwd(benchmark::State& state) { RunConv(state, 1, false); }
void BM_Conv1x1FwdBwd(benchmark::State& state) { RunConv(state, 1, true); }

void Sizes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"C", "B", "path"})->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();
  b->UseRealTime();
  for (int path : {0, 1, 2, 3})
    for (int batch : {4, 1})
      for (int c : {128, 192, 256, 384}) b->Args({c, batch, path});
}

BENCHMARK(BM_Conv3x3Fwd)->Apply(Sizes);
BENCHMARK(BM_Conv3x3FwdBwd)->Apply(Sizes);
BENCHMARK(BM_Conv1x1Fwd)->Apply(Sizes);
BENCHMARK(BM_Conv1x1FwdBwd)->Apply(Sizes);

}  // namespace
}  // namespace flowclas

BENCHMARK_MAIN();
