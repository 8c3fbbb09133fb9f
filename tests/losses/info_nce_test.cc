// L_con: PyTorch's values and gradients on fixed sampled sets, gradchecks through the gathers,
// and the sampling rules (N, the empty-background rule, seeded and category-correct sets).
#include "losses/info_nce.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <set>

#include "graph/ops/normalize.h"
#include "tests/gradcheck.h"
#include "tests/json_fixtures.h"

namespace flowclas {
namespace {

using testing::AllClose;
using testing::GradCheck;
using testing::IndicesOf;
using testing::JsonFixture;
using testing::RandomNormal;
using testing::ShapeOf;
using testing::TensorOf;

ContrastiveSets SetsOf(const nlohmann::json& fx) {
  ContrastiveSets s;
  s.mix_outlier = IndicesOf(fx["mix_outlier"]);
  s.mix_inlier = IndicesOf(fx["mix_inlier"]);
  s.out_object = IndicesOf(fx["out_object"]);
  s.out_background = IndicesOf(fx["out_background"]);
  return s;
}

template <typename T>
void ExpectMatchesTorch(const char* name, double tol) {
  const auto& fx = JsonFixture("losses.json")[name];
  Var<T> rows(TensorOf<T>(fx["rows"], ShapeOf(fx["shape"])), true);
  const Var<T> loss = ContrastiveLoss(rows, SetsOf(fx), fx["tau"].get<double>());
  EXPECT_NEAR(loss.value()[0], fx["loss"].get<double>(), tol * fx["loss"].get<double>()) << name;
  Backward(loss);
  EXPECT_TRUE(AllClose(rows.grad(), fx["grad"], tol)) << name;
}

TEST(InfoNce, MatchesTorchOnFixedSets) {
  ExpectMatchesTorch<double>("info_nce_with_background", 1e-12);
  ExpectMatchesTorch<double>("info_nce_without_background", 1e-12);
  ExpectMatchesTorch<float>("info_nce_with_background", 2e-5);
  ExpectMatchesTorch<float>("info_nce_without_background", 2e-5);
}

TEST(InfoNce, PassesGradcheckThroughGathersAndNormalisation) {
  // 14 rows of C' = 3: mix rows 0..7, x_out rows 8..13; N = 2.
  ContrastiveSets sets;
  sets.mix_outlier = {5, 1};
  sets.mix_inlier = {0, 6};
  sets.out_object = {9, 13};
  sets.out_background = {10, 8};
  const Tensor<double> x = RandomNormal(Shape{14, 3}, 21);
  for (bool background : {true, false}) {
    ContrastiveSets s = sets;
    if (!background) s.out_background.clear();
    const auto f = [&](const auto& in) { return ContrastiveLoss(L2Normalize(in[0], 1), s, 0.13); };
    EXPECT_TRUE(GradCheck(f, {x}));
    EXPECT_TRUE(testing::FloatMatchesDouble(f, {x}, 1e-4));
  }
}

TEST(InfoNce, SelfIsNeitherPositiveNorNegative) {
  // One anchor per label and nothing else: each anchor has no positive, so the loss is 0.
  Tensor<double> a(Shape{2, 2}, std::vector<double>{1, 0, 0, 1});
  EXPECT_EQ(SupervisedInfoNce(a, {1, 0}, a, {1, 0}, 0.5)[0], 0.0);
  // With a positive p and a negative n: loss = -log(e^{a.p/t} / (e^{a.p/t} + e^{a.n/t})) averaged.
  Tensor<double> q(Shape{3, 2}, std::vector<double>{1, 0, 0, 1, 0.6, 0.8});
  const double t = 0.5;
  const double l0 = -std::log(std::exp(0.6 / t) / (std::exp(0.6 / t) + std::exp(0.0 / t)));
  const double l1 = -std::log(std::exp(0.8 / t) / (std::exp(0.8 / t) + std::exp(0.0 / t)));
  // The contrast set starts with the anchor itself (its "self" column), then n, then p.
  EXPECT_NEAR(SupervisedInfoNce(Tensor<double>(Shape{1, 2}, std::vector<double>{1, 0}), {1}, q,
                                {1, 0, 1}, t)[0],
              l0, 1e-14);
  Tensor<double> q1(Shape{3, 2}, std::vector<double>{0, 1, 1, 0, 0.6, 0.8});
  EXPECT_NEAR(SupervisedInfoNce(Tensor<double>(Shape{1, 2}, std::vector<double>{0, 1}), {0}, q1,
                                {0, 1, 0}, t)[0],
              l1, 1e-14);
}

// Mix labels: 2 images of 3 x 4 with `n_out` outlier pixels; x_out: 1 image of 3 x 4.
Tensor<uint8_t> Labels(int64_t batch, int n_254, int n_255, uint8_t inlier) {
  Tensor<uint8_t> t(Shape{batch, 3, 4}, inlier);
  for (int i = 0; i < n_254; ++i) t[i] = kOutlierLabel;
  for (int i = 0; i < n_255; ++i) t[t.numel() - 1 - i] = kVoidLabel;
  return t;
}

TEST(InfoNce, SamplingTakesTheSmallestSetAndCategoriesAreRight) {
  std::mt19937_64 rng(3);
  const Tensor<uint8_t> mix = Labels(2, 5, 4, 7);  // 5 outliers, 15 inliers
  const Tensor<uint8_t> out = Labels(1, 6, 3, 0);  // 6 objects, 3 background
  const ContrastiveSets s = SampleContrastiveSets(mix, out, 512, &rng);
  EXPECT_EQ(s.n(), 3);
  ASSERT_TRUE(s.uses_background());
  for (int64_t i : s.mix_outlier) EXPECT_EQ(mix[i], kOutlierLabel);
  for (int64_t i : s.mix_inlier) EXPECT_TRUE(IsInlierLabel(mix[i]));
  for (int64_t i : s.out_object) EXPECT_EQ(out[i - mix.numel()], kOutlierLabel);
  for (int64_t i : s.out_background) EXPECT_EQ(out[i - mix.numel()], 0);
  for (const auto* v : {&s.mix_outlier, &s.mix_inlier, &s.out_object, &s.out_background})
    EXPECT_EQ(std::set<int64_t>(v->begin(), v->end()).size(), v->size()) << "without replacement";
  EXPECT_EQ(SampleContrastiveSets(mix, out, 2, &rng).n(), 2) << "max_views caps N";
}

TEST(InfoNce, EmptyBackgroundIsLeftOutOfTheMinAndTheContrastSet) {
  std::mt19937_64 rng(4);
  const Tensor<uint8_t> mix = Labels(2, 5, 0, 1);
  const Tensor<uint8_t> out = Labels(1, 4, 8, 0);  // 4 objects, the rest void: no background
  const ContrastiveSets s = SampleContrastiveSets(mix, out, 512, &rng);
  EXPECT_EQ(s.n(), 4);
  EXPECT_FALSE(s.uses_background());
}

TEST(InfoNce, NoOutlierGivesNZeroAndAZeroLoss) {
  std::mt19937_64 rng(5);
  const ContrastiveSets s = SampleContrastiveSets(Labels(2, 0, 0, 1), Labels(1, 4, 0, 0), 512, &rng);
  EXPECT_EQ(s.n(), 0);
  Var<double> rows(RandomNormal(Shape{36, 3}, 1), true);
  const Var<double> loss = ContrastiveLoss(rows, s, 0.13);
  EXPECT_EQ(loss.value()[0], 0.0);
  EXPECT_FALSE(loss.requires_grad());
}

TEST(InfoNce, SamplingIsSeededAndCoversThePool) {
  const Tensor<uint8_t> mix = Labels(2, 8, 0, 1), out = Labels(1, 8, 0, 0);
  std::mt19937_64 a(11), b(11), c(12);
  const ContrastiveSets sa = SampleContrastiveSets(mix, out, 4, &a);
  const ContrastiveSets sb = SampleContrastiveSets(mix, out, 4, &b);
  const ContrastiveSets sc = SampleContrastiveSets(mix, out, 4, &c);
  EXPECT_EQ(sa.mix_inlier, sb.mix_inlier);
  EXPECT_EQ(sa.out_background, sb.out_background);
  EXPECT_NE(sa.mix_inlier, sc.mix_inlier);
  // Over many draws every inlier pixel gets picked (a uniform subset, not a fixed prefix).
  std::set<int64_t> seen;
  for (int k = 0; k < 200; ++k) {
    const ContrastiveSets s = SampleContrastiveSets(mix, out, 4, &c);
    seen.insert(s.mix_inlier.begin(), s.mix_inlier.end());
  }
  EXPECT_EQ(seen.size(), 16u);
}

}  // namespace
}  // namespace flowclas
