// Memory-scale run of the exact metrics: `frames` synthetic frames of 2048 x 1024 (default 100,
// 210M pixels, the size of the Cityscapes-resolution benchmarks) through ExactMetrics, printing
// the time and the peak resident memory. Not a unit test (it takes tens of seconds).
//
//   eval_exact_metrics_bench [frames]

#include <sys/resource.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>

#include "eval/exact_metrics.h"

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::atoi(argv[1]) : 100;
  const int w = 2048, h = 1024;
  flowclas::eval::ExactMetrics metrics;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  cv::Mat scores(h, w, CV_32FC1);
  cv::Mat labels(h, w, CV_8UC1);
  const auto t0 = std::chrono::steady_clock::now();
  for (int f = 0; f < frames; ++f) {
    for (int r = 0; r < h; ++r) {
      float* s = scores.ptr<float>(r);
      uint8_t* y = labels.ptr<uint8_t>(r);
      for (int c = 0; c < w; ++c) {
        const float v = u(rng);
        y[c] = v < 0.01f ? 1 : (v < 0.06f ? 255 : 0);
        // Anomalies score higher on average; quantised to 2^-16 so many scores tie.
        const float raw = y[c] == 1 ? 0.5f + 0.5f * u(rng) : u(rng) * u(rng);
        s[c] = static_cast<float>(static_cast<int>(raw * 65536)) / 65536.0f;
      }
    }
    metrics.Add(scores, labels, "frame " + std::to_string(f));
  }
  const auto t1 = std::chrono::steady_clock::now();
  const flowclas::eval::PixelMetrics m = metrics.Compute();
  const auto t2 = std::chrono::steady_clock::now();
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::printf("frames %d, valid pixels %lld (anomaly %lld), thresholds %lld\n", frames,
              static_cast<long long>(m.counts.valid()), static_cast<long long>(m.counts.anomaly),
              static_cast<long long>(m.num_points));
  std::printf("AUPRC %.6f AP %.6f AUROC %.6f FPR95 %.6f\n", m.auprc, m.ap, m.auroc, m.fpr95);
  std::printf("add (incl. synthesis) %.1f s, compute %.1f s, peak RSS %.2f GB\n",
              std::chrono::duration<double>(t1 - t0).count(),
              std::chrono::duration<double>(t2 - t1).count(), usage.ru_maxrss / 1048576.0);
  return 0;
}
