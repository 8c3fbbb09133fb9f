// The hybrid objective on plain tensors (no model): each term switch turns on exactly its term,
// the total is the weighted sum of the terms computed by hand, the segmentation targets remap the
// labels as documented, N = 0 is flagged, and a non-finite term throws naming it.
#include "losses/hybrid_objective.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "graph/ops/layout.h"
#include "graph/ops/resize.h"
#include "tests/error_of.h"
#include "tests/gradcheck.h"

namespace flowclas {
namespace {

using testing::RandomNormal;

constexpr int64_t kB = 2, kC = 4, kH = 3, kW = 4, kImgH = 6, kImgW = 8, kK = 3, kProj = 5;

struct Inputs {
  HybridInputs<double> in;
  Inputs() {
    in.log_pz = Var<double>(RandomNormal(Shape{kB, 1, kH, kW}, 1));
    in.logdet = Var<double>(RandomNormal(Shape{kB, 1, kH, kW}, 2));
    in.channels = kC;
    in.projections = Var<double>(RandomNormal(Shape{2 * kB, kProj, kH, kW}, 3));
    in.logits = Var<double>(RandomNormal(Shape{kB, kK, kH, kW}, 4));
    in.mix_labels = Tensor<uint8_t>(Shape{kB, kImgH, kImgW});
    in.out_labels = Tensor<uint8_t>(Shape{kB, kImgH, kImgW});
    for (int64_t n = 0; n < kB; ++n)
      for (int64_t y = 0; y < kImgH; ++y)
        for (int64_t x = 0; x < kImgW; ++x) {
          uint8_t& m = in.mix_labels.at(0, n, y, x);
          m = static_cast<uint8_t>((x / 3 + y + n) % kK);
          if (y >= 2 && y < 5 && x >= 4) m = kOutlierLabel;
          if (x == 0 && y < 2) m = kVoidLabel;
          in.out_labels.at(0, n, y, x) = y < 2 ? kVoidLabel : (x < 4 ? 0 : kOutlierLabel);
        }
  }
};

TEST(HybridObjective, TotalIsTheWeightedSumOfTheTermsComputedByHand) {
  const Inputs i;
  const HybridObjectiveOptions options{.alpha = 1e-3, .ce_weight = 0.7, .lovasz_weight = 0.3};
  std::mt19937_64 rng(7);
  const HybridResult<double> r = HybridObjective(i.in, HybridTerms{}, options, &rng);
  std::mt19937_64 rng2(7);
  const double ml = MaskedNll(i.in.log_pz, i.in.logdet, i.in.mix_labels, kC).loss.value()[0];
  const ContrastiveSets sets = SampleContrastiveSets(
      DownsampleLabels(i.in.mix_labels, kH, kW, NearestMode::kNearest),
      DownsampleLabels(i.in.out_labels, kH, kW, NearestMode::kNearest), 512, &rng2);
  const double con = ContrastiveLoss(NchwToRows(i.in.projections), sets, 0.13).value()[0];
  const Tensor<uint8_t> seg = SegmentationLabels(i.in.mix_labels, SegmentationTarget::kInlierClasses, kK);
  const Var<double> logits = ResizeBilinear(i.in.logits, kImgH, kImgW);
  const double ce = CrossEntropy(logits, seg).value()[0], lov = LovaszSoftmax(logits, seg).value()[0];
  Tape<double>::Current().Clear();
  EXPECT_GT(r.contrastive_n, 0);
  EXPECT_NEAR(r.ml, ml, 1e-12);
  EXPECT_NEAR(r.con, con, 1e-12);
  EXPECT_NEAR(r.ce, ce, 1e-12);
  EXPECT_NEAR(r.lovasz, lov, 1e-12);
  EXPECT_NEAR(r.total, 1e-3 * ml + con + 0.7 * ce + 0.3 * lov, 1e-12);
}

TEST(HybridObjective, EachSwitchTurnsOnExactlyItsTerm) {
  const Inputs i;
  using T = SegmentationTarget;
  struct Case {
    HybridTerms terms;
    int64_t classes;
    bool con, seg, outlier;
  };
  for (const Case& c : {Case{{false, T::kNone, false}, kK, false, false, false},
                        Case{{true, T::kNone, false}, kK, true, false, false},
                        Case{{false, T::kInlierClasses, false}, kK, false, true, false},
                        Case{{false, T::kInlierVsOutlier, false}, 2, false, true, false},
                        Case{{false, T::kOutlierClass, false}, kK + 1, false, true, false},
                        Case{{false, T::kNone, true}, kK, false, false, true}}) {
    HybridInputs<double> in = i.in;
    in.logits = Var<double>(RandomNormal(Shape{kB, c.classes, kH, kW}, 5));
    if (!c.con) in.projections = Var<double>();
    std::mt19937_64 rng(1);
    const HybridResult<double> r = HybridObjective(in, c.terms, {.ce_weight = 1, .lovasz_weight = 1}, &rng);
    Tape<double>::Current().Clear();
    EXPECT_EQ(r.con != 0, c.con);
    EXPECT_EQ(r.ce != 0, c.seg);
    EXPECT_EQ(r.lovasz != 0, c.seg);
    EXPECT_EQ(r.outlier_nll != 0, c.outlier);
    EXPECT_NEAR(r.total, 1e-6 * (r.ml - r.outlier_nll) + r.con + r.ce + r.lovasz, 1e-12);
    // The weighted terms are the ones on, and the total is their weighted sum.
    ASSERT_EQ(r.weighted.size(), 1u + c.con + 2 * c.seg + c.outlier);
    EXPECT_STREQ(r.weighted[0].name, "L_ml");
    double sum = 0;
    for (const WeightedTerm<double>& t : r.weighted) sum += t.weight * ScalarValue(t.value);
    EXPECT_NEAR(sum, r.total, 1e-12);
  }
}

TEST(HybridObjective, SegmentationTargetsRemapTheLabels) {
  Tensor<uint8_t> y(Shape{1, 1, 4});
  y[0] = 0, y[1] = 1, y[2] = kOutlierLabel, y[3] = kVoidLabel;
  const Tensor<uint8_t> k = SegmentationLabels(y, SegmentationTarget::kInlierClasses, 2);
  const Tensor<uint8_t> bin = SegmentationLabels(y, SegmentationTarget::kInlierVsOutlier, 2);
  const Tensor<uint8_t> kp1 = SegmentationLabels(y, SegmentationTarget::kOutlierClass, 3);
  EXPECT_EQ(std::vector<int>(k.data(), k.data() + 4), (std::vector<int>{0, 1, 255, 255}));
  EXPECT_EQ(std::vector<int>(bin.data(), bin.data() + 4), (std::vector<int>{0, 0, 1, 255}));
  EXPECT_EQ(std::vector<int>(kp1.data(), kp1.data() + 4), (std::vector<int>{0, 1, 2, 255}));
  EXPECT_THROW(SegmentationLabels(y, SegmentationTarget::kInlierVsOutlier, 3), std::invalid_argument);
  EXPECT_THROW(SegmentationLabels(y, SegmentationTarget::kOutlierClass, 2), std::invalid_argument);
  EXPECT_EQ(SegmentationClasses(SegmentationTarget::kOutlierClass, 19), 20);
  EXPECT_EQ(SegmentationClasses(SegmentationTarget::kNone, 19), 0);
}

TEST(HybridObjective, NoOutlierPixelsFlagTheContrastiveTerm) {
  Inputs i;
  for (int64_t p = 0; p < i.in.mix_labels.numel(); ++p)
    if (i.in.mix_labels[p] == kOutlierLabel) i.in.mix_labels[p] = 0;
  std::mt19937_64 rng(1);
  const HybridResult<double> r = HybridObjective(i.in, HybridTerms{}, {}, &rng);
  Tape<double>::Current().Clear();
  EXPECT_TRUE(r.contrastive_skipped);
  EXPECT_EQ(r.contrastive_n, 0);
  EXPECT_EQ(r.con, 0.0);
  EXPECT_TRUE(std::isfinite(r.total));
}

TEST(HybridObjective, NonFiniteTermThrowsNamingIt) {
  Inputs i;
  Tensor<double> logits = i.in.logits.value().Clone();
  logits[3] = std::nan("");
  i.in.logits = Var<double>(logits);
  std::mt19937_64 rng(1);
  EXPECT_EQ(testing::ErrorOf<NonFiniteError>([&] { HybridObjective(i.in, HybridTerms{}, {}, &rng); }),
            "L_ce is NaN");
  Tape<double>::Current().Clear();
}

TEST(HybridObjective, MissingInputsAreNamed) {
  Inputs i;
  i.in.projections = Var<double>();
  std::mt19937_64 rng(1);
  EXPECT_NE(testing::ErrorOf<std::invalid_argument>([&] { HybridObjective(i.in, HybridTerms{}, {}, &rng); })
                .find("needs the projections"),
            std::string::npos);
  Tape<double>::Current().Clear();
}

}  // namespace
}  // namespace flowclas
