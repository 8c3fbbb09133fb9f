// train_step_peer: times one FlowCLAS training step and one single-image inference in exactly the
// configuration of the PyTorch peer (../shared/peers/torch_flowclas.py), and prints one JSON line
// with the peer's keys. bench/compare_peer.py runs both and prints the ratios.
//
//   data      features_mix ~ N(0,1), features_out ~ N(0,1) + 0.5 (B x C x H x W);
//             labels_mix random in [0, K-1) with [H/4:H/2, W/4:W/2] = 254;
//             labels_out 0 with [H/3:, W/3:] = 254 (all at feature resolution)
//   model     residual subnet, hidden = C1, clamp 2 tanh; projection P; K classes
//   objective full, alpha 1e-6, tau 0.13; AdamW groups as the Trainer builds them, lr 1e-6
//   timing    iters + 1 steps, the first (with the Actnorm init) dropped, median;
//             iters + 1 inferences (AnomalyScore at 8x the feature size) of features_mix[0:1],
//             the first dropped, median; peak RSS = ru_maxrss / 1024.

#include <gflags/gflags.h>
#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <random>
#include <string>
#include <vector>

#include "graph/ops/conv2d.h"
#include "graph/parallel.h"
#include "graph/process_setup.h"
#include "layers/flowclas_model.h"
#include "train/trainer.h"

DEFINE_int32(channels, 384, "C, feature channels");
DEFINE_int32(height, 32, "H, feature rows");
DEFINE_int32(width, 64, "W, feature columns");
DEFINE_int32(batch, 4, "B, mix (and outlier) batch size");
DEFINE_int32(steps, 8, "L, flow steps");
DEFINE_int32(proj, 128, "projection channels");
DEFINE_int32(classes, 19, "K, segmentation classes");
DEFINE_int32(iters, 5, "timed iterations (after one warm-up)");
DEFINE_int32(threads, 2, "worker threads");
DEFINE_int32(seed, 0, "seed of the data, the model and the sampler");
DEFINE_bool(invertible_backward, false, "the memory mode: flow activations rebuilt by inversion");
DEFINE_string(precision, "f32",
              "the convolutions' products: f32 | bf16 (graph/ops/conv2d.h; the PyTorch side's "
              "counterpart is bench/torch_autocast_peer.py)");
DEFINE_bool(train, true,
            "time the training step; --notrain times inference alone (on the untrained model), "
            "for profiling it");

namespace {

using flowclas::Shape;
using flowclas::Tensor;
namespace train = flowclas::train;

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int Run() {
  if (FLAGS_channels < 2 || FLAGS_height < 4 || FLAGS_width < 4 || FLAGS_batch < 1 ||
      FLAGS_steps < 1 || FLAGS_proj < 1 || FLAGS_classes < 2 || FLAGS_iters < 1) {
    std::fprintf(stderr, "train_step_peer: bad flags\n");
    return 2;
  }
  if (FLAGS_threads > 0) flowclas::SetNumThreads(FLAGS_threads);
  const int64_t B = FLAGS_batch, C = FLAGS_channels, H = FLAGS_height, W = FLAGS_width;

  std::mt19937_64 rng(FLAGS_seed);
  std::normal_distribution<float> normal(0.f, 1.f);
  std::uniform_int_distribution<int> cls(0, FLAGS_classes - 2);  // [0, K-1)

  flowclas::data::TrainBatch batch;
  batch.features_mix = Tensor<float>(Shape{B, C, H, W});
  batch.features_out = Tensor<float>(Shape{B, C, H, W});
  for (int64_t i = 0; i < batch.features_mix.numel(); ++i) batch.features_mix[i] = normal(rng);
  for (int64_t i = 0; i < batch.features_out.numel(); ++i) batch.features_out[i] = normal(rng) + 0.5f;
  batch.labels_mix = Tensor<uint8_t>(Shape{B, H, W});
  batch.labels_out = Tensor<uint8_t>(Shape{B, H, W});
  for (int64_t b = 0; b < B; ++b)
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x) {
        const int64_t i = (b * H + y) * W + x;
        const bool pasted = y >= H / 4 && y < H / 2 && x >= W / 4 && x < W / 2;
        batch.labels_mix[i] = pasted ? 254 : static_cast<uint8_t>(cls(rng));
        batch.labels_out[i] = (y >= H / 3 && x >= W / 3) ? 254 : 0;
      }
  batch.content = cv::Rect(0, 0, static_cast<int>(W), static_cast<int>(H));

  flowclas::SetConvPrecision(flowclas::ParseEnum<flowclas::ConvPrecision>(FLAGS_precision));

  train::TrainerOptions t;
  t.seed = FLAGS_seed;
  t.model.flow = {.channels = C,
                  .blocks = FLAGS_steps,
                  .subnet = flowclas::SubnetKind::kResidual,
                  .seed = static_cast<uint64_t>(FLAGS_seed),
                  .invertible_backward = FLAGS_invertible_backward};
  t.model.projection_channels = FLAGS_proj;
  t.model.num_classes = FLAGS_classes;
  t.mode = train::ObjectiveMode::kFull;
  t.objective.alpha = 1e-6;
  t.objective.contrastive.tau = 0.13;
  t.schedule.max_lr = 1e-6;
  t.schedule.total_steps = FLAGS_iters + 1;
  t.weight_decay = 1e-5;
  t.clip_norm = 0;
  train::Trainer trainer(t);

  // Minor page faults of each timed step (after the warm-up): a step that reuses its memory takes
  // none; each fault is a fresh 4 KiB page zeroed by the kernel. The first timed steps still meet
  // a few sizes the warm-up (with its Actnorm initialisation) did not have.
  auto minor_faults = [] {
    rusage u{};
    getrusage(RUSAGE_SELF, &u);
    return static_cast<double>(u.ru_minflt);
  };
  std::vector<double> steps, faults;
  for (int it = 0; FLAGS_train && it <= FLAGS_iters; ++it) {
    const double f0 = minor_faults(), t0 = Now();
    trainer.Step(batch);
    if (it) steps.push_back(Now() - t0), faults.push_back(minor_faults() - f0);
  }

  const flowclas::FlowClasModel<float>& model = trainer.model();
  Tensor<float> one(Shape{1, C, H, W});
  std::memcpy(one.data(), batch.features_mix.data(), sizeof(float) * C * H * W);
  std::vector<double> infers;
  double sink = 0;
  for (int it = 0; it <= FLAGS_iters; ++it) {
    const double t0 = Now();
    Tensor<float> score = model.AnomalyScore(one, H * 8, W * 8);
    if (it) infers.push_back(Now() - t0);
    sink += score[0];
  }

  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  std::string fault_list;
  for (double f : faults)
    fault_list += (fault_list.empty() ? "" : ", ") + std::to_string(int64_t(f));
  std::printf(
      "{\"peer\": \"flowclas-cpp\", \"threads\": %d, \"C\": %lld, \"H\": %lld, \"W\": %lld, "
      "\"B\": %lld, \"L\": %d, \"hidden\": %lld, \"params\": %lld, \"train_step_s\": %.6f, "
      "\"infer_s\": %.6f, \"peak_rss_mib\": %.3f, \"invertible_backward\": %s, \"check\": %.6g, "
      "\"precision\": \"%s\", \"conv3x3\": \"%s\", \"page_faults\": [%s]}\n",
      FLAGS_threads, static_cast<long long>(C), static_cast<long long>(H),
      static_cast<long long>(W), static_cast<long long>(B), FLAGS_steps,
      static_cast<long long>(C - C / 2), static_cast<long long>(model.NumParameters()),
      steps.empty() ? 0.0 : Median(steps), Median(infers), usage.ru_maxrss / 1024.0,
      FLAGS_invertible_backward ? "true" : "false", sink, FLAGS_precision.c_str(),
      flowclas::ConvImplementation(C / 2, C / 2, 3, H, W).c_str(), fault_list.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  // As the binaries start (graph/process_setup.h): the timed steps do not fault their pages in
  // afresh.
  flowclas::KeepFreedMemory();
  gflags::SetUsageMessage("times the PyTorch peer's FlowCLAS training step and inference");
  gflags::ParseCommandLineFlags(&argc, &argv, true);
  try {
    return Run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "train_step_peer: error: %s\n", e.what());
    return 1;
  }
}
