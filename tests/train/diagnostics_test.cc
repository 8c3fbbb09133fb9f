// The per-term gradient diagnostics on a tiny model: each term's norms equal a separate forward
// and backward of that term alone, the norms and cosines recompose the full gradient's norm,
// zero-weight terms and untouched groups are left out, every gradient is clear afterwards, and
// the contrastive set sizes follow the InfoNCE's sets.
#include "train/diagnostics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "graph/ops/channels.h"
#include "graph/ops/elementwise.h"
#include "optim/clip.h"
#include "tests/gradcheck.h"
#include "train/trainer.h"
#include "train/training_step.h"

namespace flowclas::train {
namespace {

constexpr int64_t kC = 6, kH = 4, kW = 8, kB = 2, kK = 3;

struct Batch {
  Tensor<float> mix, out;
  Tensor<uint8_t> mix_labels, out_labels;
};

// Inlier classes in stripes with a pasted outlier square (254); x_out an object on background.
Batch MakeBatch() {
  Batch b;
  b.mix = Cast<float>(testing::RandomNormal(Shape{kB, kC, kH, kW}, 1));
  b.out = Cast<float>(testing::RandomNormal(Shape{kB, kC, kH, kW}, 2));
  b.mix_labels = Tensor<uint8_t>(Shape{kB, kH, kW});
  b.out_labels = Tensor<uint8_t>(Shape{kB, kH, kW});
  for (int64_t i = 0; i < b.mix_labels.numel(); ++i) {
    const int64_t x = i % kW, y = (i / kW) % kH;
    b.mix_labels[i] = x < 2 && y < 2 ? 254 : static_cast<uint8_t>(x % kK);
    b.out_labels[i] = x >= 4 && y >= 2 ? 254 : 0;
  }
  return b;
}

std::unique_ptr<FlowClasModel<float>> MakeModel(ObjectiveMode mode) {
  auto model = std::make_unique<FlowClasModel<float>>(ModelForMode(
      {.flow = {.channels = kC, .blocks = 2, .seed = 4}, .projection_channels = 4}, mode, kK));
  const Batch b = MakeBatch();
  model->InitializeFromData(Concat({b.mix, b.out}, 0));
  model->set_training(true);
  // The couplings' last convs start at zero; move every parameter off its initial value so that
  // every term reaches every parameter it can.
  std::mt19937_64 rng(9);
  std::normal_distribution<float> n(0.0f, 0.05f);
  for (Var<float> p : model->Parameters())
    for (int64_t i = 0; i < p.numel(); ++i) p.mutable_value().data()[i] += n(rng);
  return model;
}

HybridResult<float> Objective(const FlowClasModel<float>& model, ObjectiveMode mode,
                              const HybridObjectiveOptions& options) {
  const Batch b = MakeBatch();
  std::mt19937_64 rng(7);  // the same contrastive sets every time
  return ObjectiveOnBatch(model, mode, options, Var<float>(b.mix), b.mix_labels, Var<float>(b.out),
                          b.out_labels, &rng);
}

bool AllGradientsClear(const FlowClasModel<float>& model) {
  for (const Var<float>& p : model.Parameters())
    if (p.has_grad()) return false;
  return true;
}

TEST(Diagnostics, EachTermsNormsEqualABackwardOfThatTermAlone) {
  const ObjectiveMode mode = ObjectiveMode::kFull;
  const HybridObjectiveOptions options{.alpha = 1e-2};
  const auto model_ptr = MakeModel(mode);
  const FlowClasModel<float>& model = *model_ptr;
  const StepDiagnostics d = DiagnoseTerms(Objective(model, mode, options), model, nullptr);
  Tape<float>::Current().Clear();
  EXPECT_TRUE(AllGradientsClear(model));
  ASSERT_EQ(d.norm.at("all").size(), 4u);  // ml, con, ce, lovasz
  const std::vector<Var<float>> heads = model.HeadParameters();
  for (size_t i = 0; i < 4; ++i) {
    // A fresh forward, and the usual Backward of weight x term alone.
    const HybridResult<float> r = Objective(model, mode, options);
    const WeightedTerm<float>& t = r.weighted[i];
    Backward(MulScalar(t.value, t.weight));
    const double all = GradNorm(model.Parameters()), head = GradNorm(heads);
    for (const Var<float>& p : model.Parameters()) p.ZeroGrad();
    const std::string key = i == 0 ? "ml" : i == 1 ? "con" : i == 2 ? "ce" : "lovasz";
    SCOPED_TRACE(key);
    EXPECT_NEAR(d.norm.at("all").at(key), all, 1e-5 * all);
    EXPECT_NEAR(d.norm.at("flow").at(key), std::sqrt(all * all - head * head), 1e-4 * all);
    if (key == "ml") {
      EXPECT_EQ(d.norm.at("heads").count("ml"), 0u);  // L_ml never reaches the heads
      EXPECT_EQ(head, 0.0);                           // no head has a gradient: an empty sum
    } else {
      EXPECT_NEAR(d.norm.at("heads").at(key), head, 1e-5 * head);
    }
  }
}

TEST(Diagnostics, NormsAndCosinesRecomposeTheFullGradient) {
  // ||sum_t g_t||^2 = sum_t ||g_t||^2 + 2 sum_{t<u} ||g_t|| ||g_u|| cos(g_t, g_u), on each group.
  const ObjectiveMode mode = ObjectiveMode::kFull;
  const auto model_ptr = MakeModel(mode);
  const FlowClasModel<float>& model = *model_ptr;
  const HybridResult<float> r = Objective(model, mode, {.alpha = 1e-2});
  const StepDiagnostics d = DiagnoseTerms(r, model, nullptr);
  Backward(r.loss);  // the step's own backward, on the retained tape
  const double all = GradNorm(model.Parameters()), head = GradNorm(model.HeadParameters());
  const std::map<std::string, double> full = {
      {"all", all}, {"heads", head}, {"flow", std::sqrt(all * all - head * head)}};
  for (const auto& [group, expected] : full) {
    SCOPED_TRACE(group);
    const std::map<std::string, double>& n = d.norm.at(group);
    double square = 0;
    for (const auto& [key, v] : n) square += v * v;
    for (const auto& [pair, c] : d.cosine.at(group)) {
      EXPECT_GE(c, -1.0);
      EXPECT_LE(c, 1.0);
      const size_t slash = pair.find('/');
      square += 2 * n.at(pair.substr(0, slash)) * n.at(pair.substr(slash + 1)) * c;
    }
    EXPECT_NEAR(std::sqrt(square), expected, 1e-4 * expected);
  }
  EXPECT_EQ(d.cosine.at("all").size(), 6u);    // 4 terms: 6 pairs
  EXPECT_EQ(d.cosine.at("heads").size(), 3u);  // con, ce, lovasz
}

TEST(Diagnostics, ZeroWeightTermsAndUntouchedGroupsAreLeftOut) {
  // Segmentation mode with both segmentation weights 0: L_ml alone, and its norm is the full one.
  const auto model = MakeModel(ObjectiveMode::kSegmentation);
  const HybridResult<float> r = Objective(*model, ObjectiveMode::kSegmentation,
                                          {.alpha = 1e-2, .ce_weight = 0, .lovasz_weight = 0});
  const StepDiagnostics d = DiagnoseTerms(r, *model, nullptr);
  Backward(r.loss);
  EXPECT_EQ(d.norm.size(), 2u);  // flow and all; no term reaches the heads
  EXPECT_EQ(d.norm.count("heads"), 0u);
  ASSERT_EQ(d.norm.at("all").size(), 1u);
  const double full = GradNorm(model->Parameters());
  EXPECT_NEAR(d.norm.at("all").at("ml"), full, 1e-5 * full);
  EXPECT_TRUE(d.cosine.empty());
  EXPECT_FALSE(d.contrastive);
  EXPECT_FALSE(ToJson(d).contains("contrastive"));

  // The baseline has no heads at all.
  const auto bare = MakeModel(ObjectiveMode::kBaseline);
  const StepDiagnostics b =
      DiagnoseTerms(Objective(*bare, ObjectiveMode::kBaseline, {.alpha = 1e-2}), *bare, nullptr);
  Tape<float>::Current().Clear();
  EXPECT_EQ(b.norm.at("flow").size(), 1u);
  EXPECT_EQ(b.norm.count("heads"), 0u);
}

TEST(Diagnostics, ContrastiveSizesFollowTheSets) {
  // N = 3 with x_out background: Q = 6 ones (mix outliers, objects) + 6 zeros; an outlier anchor
  // has 5 positives and 6 negatives, an inlier anchor 5 and 6.
  ContrastiveSizes s = ContrastiveSizesOf(3, true);
  EXPECT_EQ(s.anchors, 6);
  EXPECT_EQ(s.contrast, 12);
  EXPECT_EQ(s.positives, 3 * 5 + 3 * 5);
  EXPECT_EQ(s.negatives, 3 * 6 + 3 * 6);
  // Without background: 6 ones + 3 zeros; outlier anchors 5 positives, 3 negatives; inlier
  // anchors 2 positives, 6 negatives.
  s = ContrastiveSizesOf(3, false);
  EXPECT_EQ(s.contrast, 9);
  EXPECT_EQ(s.positives, 3 * 5 + 3 * 2);
  EXPECT_EQ(s.negatives, 3 * 3 + 3 * 6);
  s = ContrastiveSizesOf(0, true);
  EXPECT_EQ(s.anchors + s.contrast + s.positives + s.negatives, 0);

  const auto model_ptr = MakeModel(ObjectiveMode::kCLOnly);
  const FlowClasModel<float>& model = *model_ptr;
  const HybridResult<float> r = Objective(model, ObjectiveMode::kCLOnly, {});
  const StepDiagnostics d = DiagnoseTerms(r, model, nullptr);
  Tape<float>::Current().Clear();
  ASSERT_TRUE(d.contrastive);
  EXPECT_GT(r.contrastive_n, 0);
  EXPECT_EQ(d.sets.n, r.contrastive_n);
  const nlohmann::json j = ToJson(d);
  EXPECT_EQ(j["contrastive"]["anchors"], 2 * r.contrastive_n);
  EXPECT_EQ(j["grad_norm"]["heads"].size(), 1u);  // con only
  EXPECT_TRUE(j["cosine"]["flow"].contains("ml/con"));
}

}  // namespace
}  // namespace flowclas::train
