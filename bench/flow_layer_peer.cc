// flow_layer_peer: times one flow layer's forward + backward, as bench/torch_flow_layers.py times
// the same layer in PyTorch, and prints one JSON line. bench/compare_flow_layers.py runs both in
// turns and prints the table of docs/performance.md.
//
//   layer    one flow spec (layers/flow_spec.h), e.g. "invconv", "spline_coupling(bins=8)",
//            built with --seed, its parameters moved off their initial values (N(0, 0.05) added)
//            so that no coupling is the identity, its Actnorm (if any) initialised on x
//   data     x ~ N(0, 1), B x C x H x W; the loss sum(y * g) + sum(logdet * v), g, v ~ N(0, 1)
//   timing   iters + 1 forward + backward passes (parameter gradients too), the first dropped,
//            median and all samples in milliseconds
//
//   build/bench/flow_layer_peer --layer=invconv --channels=256 --batch=8

#include <gflags/gflags.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <exception>
#include <random>
#include <vector>

#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "graph/parallel.h"
#include "graph/process_setup.h"
#include "layers/flow.h"

DEFINE_string(layer, "invconv", "the flow spec to time");
DEFINE_int32(channels, 256, "C");
DEFINE_int32(height, 32, "H");
DEFINE_int32(width, 64, "W");
DEFINE_int32(batch, 8, "B");
DEFINE_int32(iters, 5, "timed iterations (after one warm-up)");
DEFINE_int32(threads, 2, "worker threads");
DEFINE_int32(seed, 0, "seed of the data and the layer");

namespace {

using flowclas::Shape;
using flowclas::Tensor;
using flowclas::Var;

Tensor<float> Normal(const Shape& shape, std::mt19937_64* rng, float stddev) {
  std::normal_distribution<float> n(0.0f, stddev);
  Tensor<float> t(shape);
  for (int64_t i = 0; i < t.numel(); ++i) t.data()[i] = n(*rng);
  return t;
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int Run() {
  flowclas::SetNumThreads(FLAGS_threads);
  std::mt19937_64 rng(FLAGS_seed + 1000);
  const Shape shape{FLAGS_batch, FLAGS_channels, FLAGS_height, FLAGS_width};
  const Tensor<float> x = Normal(shape, &rng, 1.0f);
  flowclas::Flow<float> flow(flowclas::FlowOptions{
      .channels = FLAGS_channels, .spec = FLAGS_layer, .seed = static_cast<uint64_t>(FLAGS_seed)});
  flow.InitializeFromData(x);
  for (const Var<float>& p : flow.Parameters()) {
    const Tensor<float> noise = Normal(p.shape(), &rng, 0.05f);
    for (int64_t i = 0; i < noise.numel(); ++i) p.node()->value.data()[i] += noise.data()[i];
  }
  const Var<float> g(Normal(shape, &rng, 1.0f));
  const Var<float> v(Normal(Shape{FLAGS_batch, 1, FLAGS_height, FLAGS_width}, &rng, 1.0f));
  std::vector<double> ms;
  for (int it = 0; it <= FLAGS_iters; ++it) {
    flow.ZeroGrad();
    const Var<float> input(x, /*requires_grad=*/true);
    const double start = Now();
    const flowclas::FlowResult<Var<float>> r = flow.Forward(input);
    flowclas::Backward(flowclas::Add(flowclas::Sum(flowclas::Mul(r.y, g)),
                                     flowclas::Sum(flowclas::Mul(r.logdet, v))));
    if (it > 0) ms.push_back(1e3 * (Now() - start));
  }
  std::vector<double> sorted = ms;
  std::sort(sorted.begin(), sorted.end());
  std::printf(
      "{\"layer\": \"%s\", \"spec\": \"%s\", \"C\": %d, \"B\": %d, \"H\": %d, \"W\": %d, "
      "\"threads\": %d, \"ms\": %.3f, \"samples\": [",
      FLAGS_layer.c_str(), flow.spec_text().c_str(), FLAGS_channels, FLAGS_batch, FLAGS_height,
      FLAGS_width, flowclas::NumThreads(), sorted[sorted.size() / 2]);
  for (size_t i = 0; i < ms.size(); ++i) std::printf("%s%.3f", i ? ", " : "", ms[i]);
  std::printf("]}\n");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // As the binaries start (graph/process_setup.h): the timed passes do not fault their pages in
  // afresh.
  flowclas::KeepFreedMemory();
  gflags::SetUsageMessage("times one flow layer's forward + backward");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    return Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "flow_layer_peer: error: %s\n", e.what());
    return 1;
  }
}
