// Allreduce bandwidth between the ranks of an mpirun (docs/distributed.md): the float sum
// dist::ProcessGroup::AllreduceSum runs for the gradients, at sizes from 4 KiB to 64 MiB, plus
// the bucketed path (StartAllreduceSum in kBucketFloats pieces) at the paper model's 52.4M
// parameters. Prints a Markdown table from rank 0: size, median time, algorithm bandwidth
// (bytes / time) and bus bandwidth (2 (N - 1) / N x bytes / time, what a ring moves per link).
//
//   mpirun --allow-run-as-root --oversubscribe -np 2 build/bench/allreduce_bandwidth
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include "dist/process_group.h"
#include "train/gradient_reducer.h"

namespace {

using flowclas::dist::ProcessGroup;

double Seconds(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t).count();
}

template <typename F>
double MedianSeconds(const ProcessGroup& world, int repeats, F&& f) {
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    world.Barrier();
    const auto start = std::chrono::steady_clock::now();
    f();
    double s = Seconds(start);
    world.AllreduceMax(&s, 1);  // the slowest rank's time
    t.push_back(s);
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}

void Row(const ProcessGroup& world, const char* what, int64_t floats, double s) {
  if (!world.is_root()) return;
  const double bytes = 4.0 * floats, n = world.size();
  std::printf("| %s | %.3g MiB | %.3f ms | %.2f GB/s | %.2f GB/s |\n", what, bytes / (1 << 20),
              s * 1e3, bytes / s / 1e9, 2 * (n - 1) / n * bytes / s / 1e9);
}

}  // namespace

int main() {
  const ProcessGroup& world = ProcessGroup::World();
  return world.RunOrAbort("allreduce_bandwidth", [&] {
    if (world.is_root()) {
      std::printf("%d ranks\n\n| allreduce | size | median | algbw | busbw |\n|---|---:|---:|---:|---:|\n",
                  world.size());
    }
    for (int64_t floats = 1 << 10; floats <= int64_t(1) << 24; floats *= 4) {
      std::vector<float> buffer(floats, 1.0f);
      const int repeats = floats >= (1 << 22) ? 7 : 25;
      Row(world, "one call", floats,
          MedianSeconds(world, repeats, [&] { world.AllreduceSum(buffer.data(), floats); }));
    }
    // The paper configuration's gradients, in the training loop's buckets.
    const int64_t paper = 52'400'000;
    std::vector<float> grads(paper, 1.0f);
    Row(world, "52.4M in 16 MiB buckets", paper, MedianSeconds(world, 5, [&] {
          std::vector<ProcessGroup::Pending> pending;
          for (int64_t at = 0; at < paper; at += flowclas::train::kBucketFloats)
            pending.push_back(world.StartAllreduceSum(
                grads.data() + at, std::min(flowclas::train::kBucketFloats, paper - at)));
          for (auto& p : pending) p.Wait();
        }));
    return 0;
  });
}
