// The training step's objective on a tiny model: the total is the weighted sum of independently
// computed terms, each ablation mode uses exactly its terms and heads, N = 0 is flagged, and a
// non-finite term throws NonFiniteError naming it and leaves the tape empty.
#include "train/training_step.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "graph/ops/channels.h"
#include "graph/ops/layout.h"
#include "graph/ops/resize.h"
#include "tests/gradcheck.h"
#include "train/trainer.h"

namespace flowclas::train {
namespace {

using testing::RandomNormal;

constexpr int64_t kB = 2, kC = 4, kH = 3, kW = 4, kImgH = 6, kImgW = 8;

FlowClasModelOptions TinyModel(int64_t classes) {
  FlowClasModelOptions o;
  o.flow.channels = kC;
  o.flow.blocks = 2;
  o.flow.seed = 1;
  o.projection_channels = 3;
  o.num_classes = classes;
  return o;
}

struct Batch {
  Var<double> mix, out;
  Tensor<uint8_t> mix_labels{Shape{kB, kImgH, kImgW}}, out_labels{Shape{kB, kImgH, kImgW}};
};

// Mix labels: classes 0..2 with a pasted 254 block and a void strip; x_out: object, background, pad.
Batch MakeBatch(bool with_outliers = true) {
  Batch b;
  b.mix = Var<double>(RandomNormal(Shape{kB, kC, kH, kW}, 1));
  b.out = Var<double>(RandomNormal(Shape{kB, kC, kH, kW}, 2, 0.5));
  for (int64_t n = 0; n < kB; ++n)
    for (int64_t y = 0; y < kImgH; ++y)
      for (int64_t x = 0; x < kImgW; ++x) {
        uint8_t& m = b.mix_labels.at(0, n, y, x);
        m = static_cast<uint8_t>((x / 3 + y + n) % 3);
        if (with_outliers && y >= 2 && y < 5 && x >= 4) m = kOutlierLabel;
        if (x == 0 && y < 2) m = kVoidLabel;
        b.out_labels.at(0, n, y, x) = y < 2 ? kVoidLabel : (x < 4 ? 0 : kOutlierLabel);
      }
  return b;
}

template <typename T>
std::unique_ptr<FlowClasModel<T>> InitialisedModel(int64_t classes, const Batch& b) {
  auto model = std::make_unique<FlowClasModel<T>>(TinyModel(classes));
  model->InitializeFromData(Cast<T>(ConcatBatch({b.mix.value(), b.out.value()})));
  return model;
}

TEST(ObjectiveOnBatch, FullTotalIsTheWeightedSumOfIndependentlyComputedTerms) {
  const Batch b = MakeBatch();
  const auto model_ptr = InitialisedModel<double>(3, b);
  const FlowClasModel<double>& model = *model_ptr;
  std::mt19937_64 rng(7);
  const HybridResult<double> r =
      ObjectiveOnBatch(model, ObjectiveMode::kFull, {}, b.mix, b.mix_labels, b.out, b.out_labels, &rng);
  Tape<double>::Current().Clear();

  // The same terms by hand from one forward pass of the stacked batch.
  const ModelOutput<Var<double>> out = model.Forward(ConcatBatch({b.mix, b.out}));
  const auto ml = MaskedNll(SliceBatch(out.log_pz, 0, kB), SliceBatch(out.logdet, 0, kB), b.mix_labels, kC);
  std::mt19937_64 rng2(7);
  const ContrastiveSets sets = SampleContrastiveSets(
      DownsampleLabels(b.mix_labels, kH, kW, NearestMode::kNearest),
      DownsampleLabels(b.out_labels, kH, kW, NearestMode::kNearest), 512, &rng2);
  const double con = ContrastiveLoss(NchwToRows(model.Project(out.z)), sets, 0.13).value()[0];
  Tensor<uint8_t> seg = b.mix_labels.Clone();
  for (int64_t i = 0; i < seg.numel(); ++i)
    if (seg[i] == kOutlierLabel) seg[i] = kVoidLabel;
  const Var<double> logits = ResizeBilinear(SliceBatch(model.Segment(out.z), 0, kB), kImgH, kImgW);
  const double ce = CrossEntropy(logits, seg).value()[0];
  const double lov = LovaszSoftmax(logits, seg).value()[0];
  Tape<double>::Current().Clear();

  EXPECT_GT(r.contrastive_n, 0);
  EXPECT_EQ(r.contrastive_n, sets.n());
  EXPECT_TRUE(r.contrastive_background);
  EXPECT_FALSE(r.contrastive_skipped);
  EXPECT_NEAR(r.ml, ml.loss.value()[0], 1e-12);
  EXPECT_NEAR(r.nats_per_dim, ml.nats_per_dim, 1e-12);
  EXPECT_NEAR(r.con, con, 1e-12);
  EXPECT_NEAR(r.ce, ce, 1e-12);
  EXPECT_NEAR(r.lovasz, lov, 1e-12);
  EXPECT_GT(r.con, 0);
  EXPECT_GT(r.ce, 0);
  EXPECT_GT(r.lovasz, 0);
  EXPECT_NEAR(r.total, 1e-6 * r.ml + r.con + 0.5 * r.ce + 0.5 * r.lovasz, 1e-12);
  EXPECT_NEAR(r.loss.value()[0], r.total, 0);
}

TEST(ObjectiveOnBatch, BackwardReachesTheFlowAndBothHeads) {
  const Batch b = MakeBatch();
  const auto model_ptr = InitialisedModel<float>(3, b);
  const FlowClasModel<float>& model = *model_ptr;
  std::mt19937_64 rng(7);
  const Var<float> mix(Cast<float>(b.mix.value())), out(Cast<float>(b.out.value()));
  const HybridResult<float> r =
      ObjectiveOnBatch(model, ObjectiveMode::kFull, {}, mix, b.mix_labels, out, b.out_labels, &rng);
  ASSERT_TRUE(std::isfinite(r.total));
  Backward(r.loss);
  int with_grad = 0;
  const std::vector<Var<float>> params = model.Parameters();
  for (const Var<float>& p : params) with_grad += p.has_grad();
  EXPECT_EQ(with_grad, static_cast<int>(params.size())) << "every parameter gets a gradient in kFull";
  for (const Var<float>& p : params) p.ZeroGrad();
}

TEST(ObjectiveOnBatch, EachModeUsesItsTerms) {
  const Batch b = MakeBatch();
  struct Case {
    ObjectiveMode mode;
    int64_t classes;
    bool con, seg, outlier;
  };
  for (const Case& c : {Case{ObjectiveMode::kBaseline, 0, false, false, false},
                        Case{ObjectiveMode::kSegmentation, 3, false, true, false},
                        Case{ObjectiveMode::kBinarySegOE, 2, false, true, false},
                        Case{ObjectiveMode::kKPlus1SegOE, 4, false, true, false},
                        Case{ObjectiveMode::kOutlierMinOE, 0, false, false, true},
                        Case{ObjectiveMode::kCLOnly, 0, true, false, false},
                        Case{ObjectiveMode::kFull, 3, true, true, false},
                        Case{ObjectiveMode::kKPlus1SegCL, 4, true, true, false}}) {
    SCOPED_TRACE(NameOf(c.mode));
    auto model_ptr = std::make_unique<FlowClasModel<double>>(ModelForMode(TinyModel(3), c.mode, 3));
    model_ptr->InitializeFromData(ConcatBatch({b.mix.value(), b.out.value()}));
    const FlowClasModel<double>& model = *model_ptr;
    EXPECT_EQ(model.options().num_classes, c.classes);
    EXPECT_EQ(model.has_projection_head(), c.con);
    std::mt19937_64 rng(1);
    const HybridResult<double> r = ObjectiveOnBatch(
        model, c.mode, {.ce_weight = 1.0, .lovasz_weight = 1.0}, b.mix, b.mix_labels, b.out, b.out_labels, &rng);
    Tape<double>::Current().Clear();
    EXPECT_EQ(r.con != 0, c.con);
    EXPECT_EQ(r.ce != 0, c.seg);
    EXPECT_EQ(r.lovasz != 0, c.seg);
    EXPECT_EQ(r.outlier_nll != 0, c.outlier);
    EXPECT_NEAR(r.total, 1e-6 * (r.ml - r.outlier_nll) + r.con + r.ce + r.lovasz, 1e-12);
  }
}

TEST(ObjectiveOnBatch, ModesWithoutOutliersRunOnTheMixImagesAlone) {
  // Baseline on the mix batch alone equals L_ml of a forward pass of the mix features only.
  const Batch b = MakeBatch(/*with_outliers=*/false);
  const auto model_ptr = InitialisedModel<double>(0, b);
  const FlowClasModel<double>& model = *model_ptr;
  const HybridResult<double> r = ObjectiveOnBatch(model, ObjectiveMode::kBaseline, {}, b.mix, b.mix_labels,
                                                  Var<double>(), Tensor<uint8_t>(), nullptr);
  const ModelOutput<Var<double>> out = model.Forward(b.mix);
  EXPECT_NEAR(r.ml, MaskedNll(out.log_pz, out.logdet, b.mix_labels, kC).loss.value()[0], 1e-12);
  EXPECT_NEAR(r.total, 1e-6 * r.ml, 1e-18);
  Tape<double>::Current().Clear();
  const auto with_heads = InitialisedModel<double>(3, b);
  EXPECT_THROW(ObjectiveOnBatch(*with_heads, ObjectiveMode::kCLOnly, {}, b.mix, b.mix_labels,
                                Var<double>(), Tensor<uint8_t>(), nullptr),
               std::invalid_argument);
}

TEST(ObjectiveOnBatch, SegmentationHeadSizeMustFitTheMode) {
  const Batch b = MakeBatch();
  const auto model_ptr = InitialisedModel<double>(3, b);
  const FlowClasModel<double>& model = *model_ptr;
  std::mt19937_64 rng(1);
  EXPECT_THROW(ObjectiveOnBatch(model, ObjectiveMode::kBinarySegOE, {}, b.mix, b.mix_labels, b.out,
                                b.out_labels, &rng),
               std::invalid_argument);
  // class 2 is an inlier
  EXPECT_THROW(ObjectiveOnBatch(model, ObjectiveMode::kKPlus1SegOE, {}, b.mix, b.mix_labels, b.out,
                                b.out_labels, &rng),
               std::invalid_argument);
  EXPECT_EQ(Tape<double>::Current().size(), 0u) << "an error leaves nothing on the tape";
}

TEST(ObjectiveOnBatch, NoOutlierPixelsFlagTheStep) {
  const Batch b = MakeBatch(/*with_outliers=*/false);
  const auto model_ptr = InitialisedModel<double>(3, b);
  const FlowClasModel<double>& model = *model_ptr;
  std::mt19937_64 rng(1);
  const HybridResult<double> r =
      ObjectiveOnBatch(model, ObjectiveMode::kFull, {}, b.mix, b.mix_labels, b.out, b.out_labels, &rng);
  Tape<double>::Current().Clear();
  EXPECT_TRUE(r.contrastive_skipped);
  EXPECT_EQ(r.contrastive_n, 0);
  EXPECT_EQ(r.con, 0.0);
  EXPECT_TRUE(std::isfinite(r.total));
}

TEST(ObjectiveOnBatch, NonFiniteTermThrowsNamingItAndLeavesTheTapeEmpty) {
  Batch b = MakeBatch();
  const auto model_ptr = InitialisedModel<double>(3, b);
  const FlowClasModel<double>& model = *model_ptr;
  // NaN x_out features: the mix images' L_ml never sees them (the flow is per image), the
  // contrastive rows of x_out do.
  Tensor<double> out(b.out.value().shape(), std::nan(""));
  std::mt19937_64 rng(1);
  try {
    ObjectiveOnBatch(model, ObjectiveMode::kFull, {}, b.mix, b.mix_labels, Var<double>(out), b.out_labels, &rng);
    FAIL() << "expected NonFiniteError";
  } catch (const NonFiniteError& e) {
    EXPECT_EQ(std::string(e.what()), "L_con is NaN (objective mode full)");
  }
  EXPECT_EQ(Tape<double>::Current().size(), 0u);
  // A NaN in the mix features makes L_ml itself NaN, the first term checked.
  Tensor<double> mix = b.mix.value().Clone();
  mix.at(1, 2, 1, 1) = std::nan("");
  try {
    ObjectiveOnBatch(model, ObjectiveMode::kFull, {}, Var<double>(mix), b.mix_labels, b.out, b.out_labels, &rng);
    FAIL() << "expected NonFiniteError";
  } catch (const NonFiniteError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("L_ml is NaN", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace flowclas::train
