// End-to-end training on synthetic feature maps, and bit-for-bit resume from a checkpoint.
//
// Features are drawn per pixel from Gaussian mixtures: K = 3 inlier classes, an outlier mixture
// (the pasted objects and x_out's objects), and a background mixture (x_out's background). A few
// hundred steps must drive the objective down and separate held-out outliers from inliers by the
// anomaly score; the likelihood-only baseline is trained and reported beside it.
#include "train/trainer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "eval/exact_metrics.h"
#include "graph/buffer_pool.h"
#include "optim/schedule.h"
#include "tests/error_of.h"
#include "tests/temp_path.h"

namespace flowclas::train {
namespace {

constexpr int64_t kC = 8, kH = 8, kW = 16, kB = 4, kK = 3;

struct Mixtures {
  std::vector<std::vector<double>> inlier, outlier, background;
  Mixtures() {
    std::mt19937_64 rng(123);
    std::normal_distribution<double> n(0.0, 1.5);
    auto draw = [&](int count) {
      std::vector<std::vector<double>> means(count, std::vector<double>(kC));
      for (auto& m : means)
        for (double& v : m) v = n(rng);
      return means;
    };
    inlier = draw(kK);
    outlier = draw(2);
    background = draw(2);
  }
};

void FillPixel(const std::vector<double>& mean, std::mt19937_64* rng, Tensor<float>* f, int64_t b,
               int64_t y, int64_t x) {
  std::normal_distribution<double> noise(0.0, 0.5);
  for (int64_t c = 0; c < kC; ++c) f->at(b, c, y, x) = static_cast<float>(mean[c] + noise(*rng));
}

// A batch: mix images = inlier class stripes with a pasted outlier rectangle (254) and a void
// strip; x_out = an outlier object (254) on background (0).
data::TrainBatch MakeBatch(const Mixtures& m, int64_t step) {
  std::mt19937_64 rng(1000 + step);
  data::TrainBatch batch;
  batch.step = step;
  batch.features_mix = Tensor<float>(Shape{kB, kC, kH, kW});
  batch.features_out = Tensor<float>(Shape{kB, kC, kH, kW});
  batch.labels_mix = Tensor<uint8_t>(Shape{kB, kH, kW});
  batch.labels_out = Tensor<uint8_t>(Shape{kB, kH, kW});
  std::uniform_int_distribution<int64_t> oy(0, kH - 3), ox(0, kW - 4), comp(0, 1);
  for (int64_t b = 0; b < kB; ++b) {
    const int64_t y0 = oy(rng), x0 = ox(rng), y1 = oy(rng), x1 = ox(rng);
    for (int64_t y = 0; y < kH; ++y)
      for (int64_t x = 0; x < kW; ++x) {
        const bool pasted = y >= y0 && y < y0 + 3 && x >= x0 && x < x0 + 4;
        const int64_t cls = (x / 3 + y / 4 + b) % kK;
        uint8_t& label = batch.labels_mix[(b * kH + y) * kW + x];
        if (pasted) {
          label = 254;
          FillPixel(m.outlier[comp(rng)], &rng, &batch.features_mix, b, y, x);
        } else {
          label = y == kH - 1 ? 255 : static_cast<uint8_t>(cls);  // bottom row void
          FillPixel(m.inlier[cls], &rng, &batch.features_mix, b, y, x);
        }
        const bool object = y >= y1 && y < y1 + 3 && x >= x1 && x < x1 + 4;
        batch.labels_out[(b * kH + y) * kW + x] = object ? 254 : 0;
        FillPixel(object ? m.outlier[comp(rng)] : m.background[comp(rng)], &rng,
                  &batch.features_out, b, y, x);
      }
  }
  return batch;
}

TrainerOptions SmallRun(ObjectiveMode mode, int64_t steps) {
  TrainerOptions t;
  t.model = ModelForMode({.flow = {.channels = kC, .blocks = 2, .seed = 3}, .projection_channels = 8},
                         mode, kK);
  t.mode = mode;
  // alpha scales a sum over C x H x W dimensions: the official 1e-6 is for 768 x 37 x 74.
  t.objective.alpha = 1e-3;
  t.objective.contrastive.tau = 0.1;
  t.schedule = {.max_lr = 1e-2, .total_steps = steps};
  t.seed = 5;
  return t;
}

// Held-out frames: inlier stripes with one anomaly rectangle each (label 1).
double HeldOutAuprc(const Trainer& trainer, const Mixtures& m, double* anomaly_fraction) {
  eval::ExactMetrics metrics;
  for (int64_t frame = 0; frame < 6; ++frame) {
    data::TrainBatch b = MakeBatch(m, 50000 + frame);
    const Tensor<float> scores = trainer.model().AnomalyScore(b.features_mix, kH, kW);
    std::vector<uint8_t> labels(b.labels_mix.data(), b.labels_mix.data() + b.labels_mix.numel());
    for (uint8_t& y : labels) y = y == 254 ? 1 : (y == 255 ? 255 : 0);
    metrics.Add(scores.data(), labels.data(), scores.numel(), "held-out " + std::to_string(frame));
  }
  const eval::PixelMetrics r = metrics.Compute();
  EXPECT_TRUE(r.defined()) << r.problem;
  *anomaly_fraction = double(r.counts.anomaly) / double(r.counts.anomaly + r.counts.inlier);
  return r.auprc;
}

double TrainAndScore(ObjectiveMode mode, double* first_loss, double* last_loss, double* fraction) {
  const Mixtures m;
  const int64_t steps = 240;
  Trainer trainer(SmallRun(mode, steps));
  double first = 0, last = 0;
  for (int64_t s = 0; s < steps; ++s) {
    const double loss = trainer.Step(MakeBatch(m, s)).terms.total;
    if (s < 20) first += loss / 20;
    if (s >= steps - 20) last += loss / 20;
  }
  *first_loss = first;
  *last_loss = last;
  return HeldOutAuprc(trainer, m, fraction);
}

TEST(Trainer, FullObjectiveLearnsToSeparateOutliers) {
  double first, last, fraction;
  const double auprc = TrainAndScore(ObjectiveMode::kFull, &first, &last, &fraction);
  double bfirst, blast, bfraction;
  const double baseline = TrainAndScore(ObjectiveMode::kBaseline, &bfirst, &blast, &bfraction);
  std::cout << "[ e2e      ] full: loss " << first << " -> " << last << ", held-out AUPRC "
            << auprc << " (anomaly fraction " << fraction << ")\n"
            << "[ e2e      ] ML-only baseline: loss " << bfirst << " -> " << blast
            << ", held-out AUPRC " << baseline << "\n";
  EXPECT_LT(last, first);
  EXPECT_GT(auprc, 4 * fraction);
  EXPECT_GT(auprc, 0.6);
  EXPECT_LT(blast, bfirst);
}

TEST(Trainer, ResumeFromCheckpointIsBitForBit) {
  const Mixtures m;
  const TrainerOptions options = SmallRun(ObjectiveMode::kFull, 8);
  Trainer straight(options);
  for (int64_t s = 0; s < 8; ++s) straight.Step(MakeBatch(m, s));

  Trainer first_half(options);
  for (int64_t s = 0; s < 4; ++s) first_half.Step(MakeBatch(m, s));
  const std::string path = ::flowclas::testing::UniqueTempPath("trainer_resume.bin");
  first_half.Checkpoint().Save(path);
  Trainer resumed(options);
  resumed.Restore(Archive::Load(path));
  EXPECT_EQ(resumed.step(), 4);
  for (int64_t s = 4; s < 8; ++s) resumed.Step(MakeBatch(m, s));

  const std::vector<Var<float>> a = straight.model().Parameters(), b = resumed.model().Parameters();
  ASSERT_EQ(a.size(), b.size());
  // Bit equality on every CPU and backend: the restore brings back every state bit (parameters,
  // optimizer moments, step counts), and steps 4-7 are then the same computation on the same
  // batches in one process (same backend, same threads). Every tensor and scratch buffer is
  // 64-byte aligned (graph/aligned_buffer.h), so the trainers' different heap placement does not
  // enter.
  for (size_t i = 0; i < a.size(); ++i)
    for (int64_t j = 0; j < a[i].numel(); ++j)
      ASSERT_EQ(a[i].value()[j], b[i].value()[j]) << straight.model().ParameterNames()[i];
}

TEST(Trainer, HeadLrScaleMovesOnlyTheHeadsFaster) {
  // One step from the same start, heads at 1x and 10x the flow's lr. The first step's gradient
  // does not depend on the lr, so the flow's parameters must come out bit for bit the same, and
  // every head parameter that moved must have moved 10x as far (Adam's first step is lr g/|g|).
  const Mixtures m;
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 8);
  options.weight_decay = 0;  // decay would add its own (also scaled) term
  Trainer plain(options);
  options.head_lr_scale = 10;
  Trainer fast(options);
  const std::vector<Var<float>> start = Trainer(options).model().Parameters();
  plain.Step(MakeBatch(m, 0));
  fast.Step(MakeBatch(m, 0));
  const std::vector<Var<float>> heads = plain.model().HeadParameters();
  const std::vector<Var<float>> a = plain.model().Parameters(), b = fast.model().Parameters();
  const std::vector<std::string> names = plain.model().ParameterNames();
  int moved_heads = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    const bool head = Contains(heads, a[i]);
    for (int64_t j = 0; j < a[i].numel(); ++j) {
      const double x0 = start[i].value()[j];
      if (!head) {
        // Bit equality: the flow's step is the same arithmetic in both trainers (the same
        // gradient, lr, moments); one computation, one result, as every buffer is 64-byte
        // aligned (graph/aligned_buffer.h).
        ASSERT_EQ(a[i].value()[j], b[i].value()[j]) << names[i];
        continue;
      }
      const double step_plain = a[i].value()[j] - x0, step_fast = b[i].value()[j] - x0;
      if (step_plain == 0) continue;  // no gradient there (e.g. an unused class's bias)
      ++moved_heads;
      ASSERT_NEAR(step_fast / step_plain, 10.0, 1e-2) << names[i] << "[" << j << "]";
    }
  }
  EXPECT_GT(moved_heads, 100);
}

TEST(Trainer, HeadWarmupFreezesEverythingButTheHeadsThenTrainsAll) {
  // Steps 0-2 are the heads' warm-up: after step 0 (whose data-dependent Actnorm init sets the
  // flow's start), no parameter outside the heads moves, while the heads do; step 3 moves the
  // flow: the base and each coupling's zero-initialised last conv (the only subnet weights with
  // a gradient while that conv is zero).
  const Mixtures m;
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 6);
  options.head_warmup_steps = 3;
  Trainer trainer(options);
  auto snapshot = [&] {
    std::vector<Tensor<float>> v;
    for (const Var<float>& p : trainer.model().Parameters()) v.push_back(p.value().Clone());
    return v;
  };
  trainer.Step(MakeBatch(m, 0));
  const std::vector<Tensor<float>> after_first = snapshot();
  trainer.Step(MakeBatch(m, 1));
  trainer.Step(MakeBatch(m, 2));
  const std::vector<Tensor<float>> after_warmup = snapshot();
  trainer.Step(MakeBatch(m, 3));
  const std::vector<Tensor<float>> after_flow_step = snapshot();

  const std::vector<Var<float>> params = trainer.model().Parameters();
  const std::vector<Var<float>> heads = trainer.model().HeadParameters();
  const std::vector<std::string> names = trainer.model().ParameterNames();
  auto moved = [](const Tensor<float>& a, const Tensor<float>& b) {
    for (int64_t j = 0; j < a.numel(); ++j)
      if (a[j] != b[j]) return true;
    return false;
  };
  auto ends_with = [](const std::string& s, const std::string& suffix) {
    return s.size() >= suffix.size() &&
           s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
  };
  int heads_moved = 0, last_convs_moved = 0;
  for (size_t i = 0; i < params.size(); ++i) {
    if (Contains(heads, params[i])) {
      heads_moved += moved(after_first[i], after_warmup[i]);
      continue;
    }
    EXPECT_FALSE(moved(after_first[i], after_warmup[i])) << names[i] << " moved in the warm-up";
    EXPECT_TRUE(params[i].requires_grad()) << names[i] << " stayed frozen";
    const bool flow_step_moves =
        ends_with(names[i], "mu") || ends_with(names[i], "subnet.out.weight");
    if (flow_step_moves) {
      EXPECT_TRUE(moved(after_warmup[i], after_flow_step[i])) << names[i] << " did not move";
    }
    last_convs_moved += ends_with(names[i], "subnet.out.weight");
  }
  EXPECT_GT(heads_moved, 0);
  EXPECT_EQ(last_convs_moved, 2);  // one per block
}

TEST(Trainer, HeadWarmupMustLeaveFlowStepsAndNeedsHeads) {
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 4);
  options.head_warmup_steps = 4;
  EXPECT_THROW(Trainer{options}, std::invalid_argument);
  options.head_warmup_steps = -1;
  EXPECT_THROW(Trainer{options}, std::invalid_argument);
  TrainerOptions baseline = SmallRun(ObjectiveMode::kBaseline, 4);
  baseline.head_warmup_steps = 2;
  try {
    Trainer t(baseline);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("trains no head"), std::string::npos) << e.what();
  }
}

TEST(Trainer, SegmentationFadeScalesTheCeAndLovaszWeightsAlongItsCosine) {
  // From step 3 of 8, w_ce and w_Lovasz fall along CosineFade to exactly 0 at step 7, while L_ml
  // and L_con keep theirs; up to step 3 (scale 1) the run is the unfaded one bit for bit.
  const Mixtures m;
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 8);
  Trainer plain(options);
  options.segmentation_fade_start = 3;
  Trainer faded(options);
  for (int64_t s = 0; s < 8; ++s) {
    const StepReport a = plain.Step(MakeBatch(m, s)), b = faded.Step(MakeBatch(m, s));
    const double scale = CosineFade(s, 3, 8);
    EXPECT_EQ(a.segmentation_scale, 1.0);
    EXPECT_EQ(b.segmentation_scale, scale) << "step " << s;  // the trainer calls CosineFade too
    ASSERT_EQ(b.terms.weighted.size(), 4u);
    for (const WeightedTerm<float>& t : b.terms.weighted) {
      const std::string name = t.name;
      const double want = name == "L_ml"    ? options.objective.alpha
                          : name == "L_con" ? 1.0
                                            : 0.5 * scale;
      EXPECT_DOUBLE_EQ(t.weight, want) << name << " at step " << s;  // one product: 1 rounding
    }
    if (s <= 3) {
      // Bit equality: at scale 1 the weights are 0.5 * 1.0 = 0.5 exactly, so the two trainers do
      // the same computation; one result wherever their buffers lie (64-byte aligned).
      EXPECT_EQ(a.terms.total, b.terms.total) << "step " << s;
    } else if (s == 4) {
      EXPECT_NE(a.terms.total, b.terms.total);
    }
  }
  // 1 + cos(fl(pi)) = 0 exactly: cos(fl(pi)) = -1 + 7.5e-33, which every libm variant (glibc
  // picks an FMA or an SSE2 one by the CPU) rounds to -1.
  EXPECT_EQ(CosineFade(7, 3, 8), 0.0);
}

TEST(Trainer, SegmentationFadeNeedsSegmentationTermsAndAStepToFadeOver) {
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 8);
  options.segmentation_fade_start = 7;  // the last step: nothing to fade over
  EXPECT_THROW(Trainer{options}, std::invalid_argument);
  options.segmentation_fade_start = -1;
  EXPECT_THROW(Trainer{options}, std::invalid_argument);
  for (ObjectiveMode mode : {ObjectiveMode::kBaseline, ObjectiveMode::kCLOnly}) {
    TrainerOptions no_head = SmallRun(mode, 8);
    no_head.segmentation_fade_start = 3;
    EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] {
                Trainer t(no_head);
              }).find("has no segmentation terms to fade"),
              std::string::npos)
        << NameOf(mode);
  }
}

TEST(Trainer, InvertibleBackwardTrainsLikeTheStoredMode) {
  // The whole objective (NLL, InfoNCE, CE, Lovasz) through the memory mode's rebuilt activations:
  // the same loss and gradient norm at every step, to float rounding.
  const Mixtures m;
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 4);
  Trainer stored(options);
  options.model.flow.invertible_backward = true;
  Trainer rebuilt(options);
  for (int64_t s = 0; s < 4; ++s) {
    const StepReport a = stored.Step(MakeBatch(m, s));
    const StepReport b = rebuilt.Step(MakeBatch(m, s));
    EXPECT_NEAR(b.terms.total, a.terms.total, 1e-5 * std::abs(a.terms.total)) << "step " << s;
    EXPECT_NEAR(b.grad_norm, a.grad_norm, 1e-4 * a.grad_norm) << "step " << s;
  }
  // AdamW's first steps move each parameter by about lr * sign(g) whatever |g| is, so a gradient
  // entry that rounding pushes across zero moves its parameter by up to 2 lr = 2e-2; a wrong
  // gradient would do that everywhere.
  const std::vector<Var<float>> a = stored.model().Parameters(), b = rebuilt.model().Parameters();
  double worst = 0;
  for (size_t i = 0; i < a.size(); ++i)
    for (int64_t j = 0; j < a[i].numel(); ++j)
      worst = std::max(worst, double(std::abs(a[i].value()[j] - b[i].value()[j])));
  EXPECT_LT(worst, 2e-3);
}

TEST(Trainer, StepsAfterTheSecondTakeNoNewMemory) {
  // Activation memory is reused from step to step (graph/buffer_pool.h): once each size class
  // has been met, a step of the same shapes allocates no new block. The first step differs (the
  // Actnorm initialisation); the tensors here (B 4+4, C 16, 32 x 32) are above the pool's
  // 64 KiB threshold.
  if (BufferPoolLimit() == 0)
    GTEST_SKIP() << "the buffer pool is off (an AddressSanitizer build, or "
                    "FLOWCLAS_BUFFER_POOL_MIB=0)";
  constexpr int64_t C = 16, H = 32, W = 32, B = 4;
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 8);
  options.model =
      ModelForMode({.flow = {.channels = C, .blocks = 2, .seed = 3}, .projection_channels = 8},
                   ObjectiveMode::kFull, kK);
  Trainer trainer(options);
  std::mt19937_64 rng(11);
  std::normal_distribution<float> noise(0.f, 1.f);
  data::TrainBatch batch;
  batch.features_mix = Tensor<float>(Shape{B, C, H, W});
  batch.features_out = Tensor<float>(Shape{B, C, H, W});
  for (int64_t i = 0; i < batch.features_mix.numel(); ++i) {
    batch.features_mix[i] = noise(rng);
    batch.features_out[i] = noise(rng) + 0.5f;
  }
  batch.labels_mix = Tensor<uint8_t>(Shape{B, H, W});
  batch.labels_out = Tensor<uint8_t>(Shape{B, H, W});
  for (int64_t b = 0; b < B; ++b)
    for (int64_t y = 0; y < H; ++y)
      for (int64_t x = 0; x < W; ++x) {
        const bool object = y >= H / 4 && y < H / 2 && x >= W / 4 && x < W / 2;
        batch.labels_mix[(b * H + y) * W + x] =
            object ? 254 : static_cast<uint8_t>((x / 8 + b) % kK);
        batch.labels_out[(b * H + y) * W + x] = y >= H / 3 && x >= W / 3 ? 254 : 0;
      }
  std::vector<int64_t> allocated;  // blocks the pool has allocated, after each step
  for (int64_t s = 0; s < 6; ++s) {
    batch.step = s;
    trainer.Step(batch);
    allocated.push_back(GetBufferPoolStats().allocated);
  }
  EXPECT_EQ(allocated[5], allocated[1])
      << "blocks allocated after steps 1-6: " << allocated[0] << " " << allocated[1] << " "
      << allocated[2] << " " << allocated[3] << " " << allocated[4] << " " << allocated[5];
}

TEST(Trainer, CheckpointFromAnotherConfigurationIsRefused) {
  const Mixtures m;
  Trainer small(SmallRun(ObjectiveMode::kFull, 4));
  small.Step(MakeBatch(m, 0));
  TrainerOptions other = SmallRun(ObjectiveMode::kFull, 4);
  other.model.flow.blocks = 3;
  Trainer deeper(other);
  try {
    deeper.Restore(small.Checkpoint());
    FAIL() << "expected ArchiveError";
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find("another configuration"), std::string::npos) << e.what();
  }
  EXPECT_EQ(deeper.step(), 0);
}

TEST(Trainer, NonFiniteFeaturesStopTheStepWithoutTouchingParameters) {
  const Mixtures m;
  Trainer trainer(SmallRun(ObjectiveMode::kFull, 4));
  trainer.Step(MakeBatch(m, 0));
  const std::vector<Var<float>> params = trainer.model().Parameters();
  std::vector<Tensor<float>> before;
  for (const auto& p : params) before.push_back(p.value().Clone());
  data::TrainBatch bad = MakeBatch(m, 1);
  bad.features_mix[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_THROW(trainer.Step(bad), NonFiniteError);
  EXPECT_EQ(trainer.step(), 1);
  for (size_t i = 0; i < params.size(); ++i)
    for (int64_t j = 0; j < params[i].numel(); ++j)  // untouched: compared with a copy
      ASSERT_EQ(params[i].value()[j], before[i][j]);
}

TEST(Trainer, ModelHeadsMustBeTheModes) {
  TrainerOptions options = SmallRun(ObjectiveMode::kFull, 4);
  options.mode = ObjectiveMode::kBaseline;  // the model still has both heads
  try {
    Trainer trainer(options);
    FAIL() << "expected std::invalid_argument";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("baseline trains no projection head"), std::string::npos)
        << e.what();
  }
  options = SmallRun(ObjectiveMode::kCLOnly, 4);
  EXPECT_EQ(options.model.num_classes, 0);
  EXPECT_EQ(options.model.projection_channels, 8);
  options.model.projection_channels = 0;
  EXPECT_THROW(Trainer{options}, std::invalid_argument);
}

TEST(Trainer, SkippedContrastiveStepsAreCountedAndSurviveResume) {
  // Mix images without pasted pixels: N = 0 every step.
  const Mixtures m;
  const TrainerOptions options = SmallRun(ObjectiveMode::kFull, 4);
  Trainer trainer(options);
  for (int64_t s = 0; s < 2; ++s) {
    data::TrainBatch b = MakeBatch(m, s);
    for (int64_t i = 0; i < b.labels_mix.numel(); ++i)
      if (b.labels_mix[i] == 254) b.labels_mix[i] = 0;
    EXPECT_TRUE(trainer.Step(b).terms.contrastive_skipped);
  }
  EXPECT_EQ(trainer.skipped_contrastive_steps(), 2);
  Trainer resumed(options);
  resumed.Restore(trainer.Checkpoint());
  EXPECT_EQ(resumed.skipped_contrastive_steps(), 2);
}

}  // namespace
}  // namespace flowclas::train
