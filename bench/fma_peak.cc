// fma_peak: this CPU's measured fp32 FMA throughput, the peak docs/performance.md divides by.
//
//   ./build/bench/fma_peak            # prints JSON: GFLOP/s for 1 and for all threads
//
// Each thread runs a loop of independent fused multiply-adds on 16 vector accumulators (enough to
// cover the FMA latency times the number of FMA pipes), 16 fp32 lanes with AVX-512 or 8 with
// AVX2, and counts 2 FLOP per lane per FMA. The best of 5 runs of ~0.2 s is reported: what the
// cores can do when nothing else runs, the ceiling for any GEMM or convolution. Compiled for
// AVX-512 / AVX2 with target attributes and chosen at run time, so the portable build has it too.
#include <immintrin.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <thread>
#include <vector>

namespace {

constexpr int64_t kIterations = 20'000'000;
constexpr int kAccumulators = 16;

__attribute__((target("avx512f"))) float RunAvx512() {
  __m512 acc[kAccumulators];
  for (int i = 0; i < kAccumulators; ++i) acc[i] = _mm512_set1_ps(1.f + i * 1e-3f);
  const __m512 a = _mm512_set1_ps(0.999999f), b = _mm512_set1_ps(1e-7f);
  for (int64_t it = 0; it < kIterations; ++it)
    for (int i = 0; i < kAccumulators; ++i) acc[i] = _mm512_fmadd_ps(acc[i], a, b);
  float out[16], sum = 0;
  for (int i = 0; i < kAccumulators; ++i) {
    _mm512_storeu_ps(out, acc[i]);
    for (float v : out) sum += v;
  }
  return sum;
}

__attribute__((target("avx2,fma"))) float RunAvx2() {
  __m256 acc[kAccumulators];
  for (int i = 0; i < kAccumulators; ++i) acc[i] = _mm256_set1_ps(1.f + i * 1e-3f);
  const __m256 a = _mm256_set1_ps(0.999999f), b = _mm256_set1_ps(1e-7f);
  for (int64_t it = 0; it < kIterations; ++it)
    for (int i = 0; i < kAccumulators; ++i) acc[i] = _mm256_fmadd_ps(acc[i], a, b);
  float out[8], sum = 0;
  for (int i = 0; i < kAccumulators; ++i) {
    _mm256_storeu_ps(out, acc[i]);
    for (float v : out) sum += v;
  }
  return sum;
}

// GFLOP/s of `threads` threads each running `kernel` once (best of 5).
double Measure(int threads, float (*kernel)(), int lanes) {
  double best = 0;
  for (int rep = 0; rep < 5; ++rep) {
    std::vector<std::thread> pool;
    std::vector<float> sink(threads);
    const auto t0 = std::chrono::steady_clock::now();
    for (int t = 0; t < threads; ++t) pool.emplace_back([&, t] { sink[t] = kernel(); });
    for (std::thread& t : pool) t.join();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const double flop = 2.0 * lanes * kAccumulators * double(kIterations) * threads;
    best = std::max(best, flop / s / 1e9);
    if (sink[0] == 12345.f) std::printf("#");  // keeps the result alive
  }
  return best;
}

}  // namespace

int main() {
  __builtin_cpu_init();
  const bool avx512 = __builtin_cpu_supports("avx512f");
  if (!avx512 && !__builtin_cpu_supports("fma")) {
    std::printf("{\"error\": \"neither AVX-512 nor AVX2+FMA\"}\n");
    return 1;
  }
  const int lanes = avx512 ? 16 : 8;
  float (*kernel)() = avx512 ? RunAvx512 : RunAvx2;
  const int cores = std::max(1u, std::thread::hardware_concurrency());
  std::printf("{\"isa\": \"%s\", \"threads\": %d, \"gflops_1_thread\": %.1f, "
              "\"gflops_all_threads\": %.1f}\n",
              avx512 ? "avx512" : "avx2", cores, Measure(1, kernel, lanes),
              Measure(cores, kernel, lanes));
  return 0;
}
