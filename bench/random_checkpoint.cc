// random_checkpoint: writes an untrained but randomised FlowCLAS checkpoint of a given shape, in
// the format flowclas_train writes (model_io/checkpoint.h), for benchmarks that need a model of
// the paper's or a preset's size without training one (bench/compare_ort.py exports it with
// flowclas_export and scores it with bench/score_peer).
//
//   random_checkpoint --out=/tmp/cpu.bin --channels=256 --blocks=8 --height=32 --width=64
//   random_checkpoint --out=/tmp/paper.bin --channels=768 --blocks=16 --height=37 --width=74
//                     --encoder=dinov2:vitb14:/tmp/vitb14.pth --flow=glow
//
// A freshly built flow is the identity on its couplings (their last convs start at zero), so
// scoring it would time real work on trivial values. Every parameter is moved off its initial
// value by seeded Gaussian noise instead:
//
//   a weight (rank >= 2, more than one output row)   += N(0, (noise / sqrt(fan_in))^2)
//   any other parameter (affines, biases, mu, ...)   += N(0, noise^2)
//
// fan_in = numel / outputs, so that a perturbed weight changes its output by about `noise` times
// its input's spread, at any width. Then each Actnorm is initialised from data (features ~ N(0,1)
// of C x --height x --width, drawn from the seed), as training's first step does: every block's
// input is standardised, so the couplings' scales stay within their clamp rather than saturating.
// stderr gets the range of the anomaly score on those features, to show it is not constant.
// noise = 0.1 by default: at C = 768, L = 16 the score then spans 0.31..0.63 and log p_Z stays
// within 1.5x of its median; at 0.3 a few tokens ran away over the 16 blocks (log p_Z -1e9,
// score 1), which makes the two sides' float differences harder to read.
//
// The checkpoint holds the model (model.*), its architecture (config.model) and the encoder spec
// (config.encoder, which flowclas_export opens for the input multiple and feature size; any spec
// of C channels).

#include <gflags/gflags.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <random>

#include "graph/archive.h"
#include "graph/enum_names.h"
#include "graph/parallel.h"
#include "layers/flowclas_model.h"
#include "layers/named_flows.h"
#include "model_io/architecture.h"
#include "model_io/checkpoint.h"

DEFINE_string(out, "", "the checkpoint to write (required)");
DEFINE_int32(channels, 256, "C, feature channels");
DEFINE_int32(blocks, 8, "L, flow blocks (of the official flow, and of named flows that take it)");
DEFINE_string(flow, "", "a flow spec or named flow (glow, fastflow(steps=8)); empty: official");
DEFINE_string(subnet, "residual", "coupling subnet: residual | simple");
DEFINE_int32(height, 32, "feature rows of the Actnorm initialisation");
DEFINE_int32(width, 64, "feature columns of the Actnorm initialisation");
DEFINE_string(encoder, "espnetv2_s2.0_cityscapes", "the encoder spec recorded (C channels)");
DEFINE_double(noise, 0.1, "the perturbation's scale (see above)");
DEFINE_uint64(seed, 0, "seed of the model, the perturbation and the initialisation's features");
DEFINE_int32(threads, 2, "worker threads");

namespace {

using flowclas::Shape;
using flowclas::Tensor;

int Run() {
  if (FLAGS_out.empty() || FLAGS_channels < 2 || FLAGS_blocks < 1 || FLAGS_height < 1 ||
      FLAGS_width < 1 || FLAGS_noise < 0) {
    std::fprintf(stderr, "random_checkpoint: --out is required; sizes must be positive\n");
    return 2;
  }
  flowclas::SetNumThreads(FLAGS_threads);
  flowclas::FlowClasModelOptions o;
  o.flow.channels = FLAGS_channels;
  o.flow.blocks = FLAGS_blocks;
  o.flow.subnet = flowclas::ParseEnum<flowclas::SubnetKind>(FLAGS_subnet);
  o.flow.seed = FLAGS_seed;
  // As flowclas_train records it: a named flow expanded with blocks, subnet and clamp.
  if (!FLAGS_flow.empty())
    o.flow.spec = flowclas::FlowSpecText(
        flowclas::ResolveFlowSpec(FLAGS_flow, {o.flow.blocks, o.flow.subnet, o.flow.coupling}));
  flowclas::FlowClasModel<float> model(o);

  std::mt19937_64 rng(FLAGS_seed + 1);
  std::normal_distribution<float> normal(0.f, 1.f);
  for (flowclas::Var<float> p : model.Parameters()) {
    const Shape& s = p.shape();
    const bool weight = s.rank() >= 2 && s[0] > 1;
    const double stddev = weight ? FLAGS_noise / std::sqrt(double(s.numel() / s[0])) : FLAGS_noise;
    for (int64_t i = 0; i < p.numel(); ++i)
      p.mutable_value()[i] += static_cast<float>(stddev * normal(rng));
  }
  Tensor<float> features(Shape{1, FLAGS_channels, FLAGS_height, FLAGS_width});
  for (int64_t i = 0; i < features.numel(); ++i) features[i] = normal(rng);
  model.InitializeFromData(features);
  model.set_training(false);

  const Tensor<float> score = model.AnomalyScore(features, FLAGS_height, FLAGS_width);
  const auto [lo, hi] = std::minmax_element(score.data(), score.data() + score.numel());
  std::fprintf(stderr, "random_checkpoint: %s, %lld parameters; score on its features %.4f..%.4f\n",
               FLAGS_out.c_str(), static_cast<long long>(model.NumParameters()), *lo, *hi);

  flowclas::Archive checkpoint, params;
  model.Save(&params);
  checkpoint.Merge("model", params);
  checkpoint.PutString("config.model", flowclas::model_io::ArchitectureJson(o).dump());
  flowclas::model_io::RecordEncoder(FLAGS_encoder, &checkpoint);
  checkpoint.Save(FLAGS_out);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  gflags::SetUsageMessage("writes an untrained, randomised FlowCLAS checkpoint of a given shape");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    return Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "random_checkpoint: error: %s\n", e.what());
    return 1;
  }
}
