// MatMul at FlowCLAS sizes, forward + backward (g_a and g_b), OpenBLAS (blas:1) and Eigen (blas:0):
//   Pixels   (B H W) x C  @  C x C      the pixel-vector view of a 1x1 conv, B = 4, 32 x 64 maps
//   InfoNCE  2N x C'  @  (4N x C')^T    anchors @ contrast^T with N = 512, C' = 128
// The GFLOP/s counter counts 2 M N K per product, three products for forward + backward.

#include <benchmark/benchmark.h>

#include "graph/ops/gemm.h"
#include "graph/ops/matmul.h"
#include "graph/parallel.h"

namespace flowclas {
namespace {

Tensor<float> Filled(const Shape& shape, float scale) {
  Tensor<float> t(shape);
  for (int64_t i = 0; i < t.numel(); ++i)
    t[i] = scale * static_cast<float>((i * 7919) % 2001 - 1000) / 1000.f;
  return t;
}

void RunMatMul(benchmark::State& state, int64_t m, int64_t k, int64_t n, bool transpose_b) {
  const bool blas = state.range(1) != 0;
  if (blas && !BlasAvailable()) {
    state.SkipWithError("built without OpenBLAS");
    return;
  }
  ScopedGemmBackend backend(blas ? GemmBackend::kBlas : GemmBackend::kEigen);
  const Var<float> a(Filled(Shape{m, k}, 1.f), /*requires_grad=*/true);
  const Var<float> b =
      Var<float>::Parameter(Filled(transpose_b ? Shape{n, k} : Shape{k, n}, 0.05f));
  const Tensor<float> seed = Filled(Shape{m, n}, 1.f);
  auto step = [&] {
    Var<float> y = MatMul(a, b, false, transpose_b);
    Backward(y, seed);
    benchmark::DoNotOptimize(b.grad().data());
    a.ZeroGrad();
    b.ZeroGrad();
  };
  step();  // warm-up (loads OpenBLAS, touches the buffers once)
  for (auto _ : state) step();
  state.counters["GFLOP/s"] =
      benchmark::Counter(2.0 * m * n * k * 3 * 1e-9, benchmark::Counter::kIsIterationInvariantRate);
  state.counters["threads"] = NumThreads();
  state.SetLabel(GemmBackendName(ActiveGemmBackend()));
}

void BM_MatMulPixels(benchmark::State& state) {
  const int64_t c = state.range(0);
  RunMatMul(state, 4 * 32 * 64, c, c, false);
}
void BM_MatMulInfoNce(benchmark::State& state) {
  RunMatMul(state, 2 * 512, state.range(0), 4 * 512, true);
}

void Backends(benchmark::internal::Benchmark* b, std::initializer_list<int> channels) {
  b->ArgNames({"C", "blas"})->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime();
  b->UseRealTime();
  for (int blas : {1, 0})
    for (int c : channels) b->Args({c, blas});
}

BENCHMARK(BM_MatMulPixels)->Apply([](auto* b) { Backends(b, {128, 192, 256, 384}); });
BENCHMARK(BM_MatMulInfoNce)->Apply([](auto* b) { Backends(b, {128}); });

}  // namespace
}  // namespace flowclas

BENCHMARK_MAIN();
