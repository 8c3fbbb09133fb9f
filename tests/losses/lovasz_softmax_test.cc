// Lovasz-Softmax: PyTorch's values and gradients for both normalisations, gradchecks of the fused
// op away from ties, and the Lovasz extension's defining property at hard predictions.
#include "losses/lovasz_softmax.h"

#include <gtest/gtest.h>

#include "tests/gradcheck.h"
#include "tests/json_fixtures.h"

namespace flowclas {
namespace {

using testing::AllClose;
using testing::GradCheck;
using testing::LabelsOf;
using testing::JsonFixture;
using testing::RandomNormal;
using testing::RandomUniform;
using testing::ShapeOf;
using testing::TensorOf;

template <typename T>
void ExpectMatchesTorch(const char* name, LovaszNormalization normalization, double tol) {
  const auto& fx = JsonFixture("losses.json")[name];
  const Shape s = ShapeOf(fx["shape"]);
  const Tensor<uint8_t> labels = LabelsOf(fx["labels"], Shape{s[0], s[2], s[3]});
  Var<T> logits(TensorOf<T>(fx["logits"], s), true);
  const Var<T> loss = LovaszSoftmax(logits, labels, {.normalization = normalization});
  EXPECT_NEAR(loss.value()[0], fx["loss"].get<double>(), tol) << name;
  Backward(loss);
  EXPECT_TRUE(AllClose(logits.grad(), fx["grad"], tol)) << name;
}

TEST(LovaszSoftmax, MatchesTorchOverAllClassesInDouble) {
  ExpectMatchesTorch<double>("lovasz_num_classes", LovaszNormalization::kNumClasses, 1e-12);
}
TEST(LovaszSoftmax, MatchesTorchOverPresentClassesInDouble) {
  ExpectMatchesTorch<double>("lovasz_present_classes", LovaszNormalization::kPresentClasses, 1e-12);
}
TEST(LovaszSoftmax, MatchesTorchInFloat) {
  ExpectMatchesTorch<float>("lovasz_num_classes", LovaszNormalization::kNumClasses, 2e-6);
  ExpectMatchesTorch<float>("lovasz_present_classes", LovaszNormalization::kPresentClasses, 2e-6);
}

// Labels with class 3 absent and one ignored pixel; random probabilities are distinct (no ties).
Tensor<uint8_t> SmallLabels() {
  return Tensor<uint8_t>(Shape{2, 2, 3}, std::vector<uint8_t>{0, 2, 1, 255, 2, 0,  //
                                                              1, 1, 0, 0, 2, 2});
}

TEST(LovaszSoftmax, FusedOpPassesGradcheckBothNormalisations) {
  const Tensor<uint8_t> labels = SmallLabels();
  const Tensor<double> p = RandomUniform(Shape{2, 4, 2, 3}, 9, 0.05, 0.95);
  for (auto normalization : {LovaszNormalization::kNumClasses, LovaszNormalization::kPresentClasses}) {
    const auto f = [&](const auto& in) {
      return LovaszSoftmaxFromProbabilities(in[0], labels, {.normalization = normalization});
    };
    EXPECT_TRUE(GradCheck(f, {p}));
    EXPECT_TRUE(testing::FloatMatchesDouble(f, {p}, 1e-5));
  }
}

TEST(LovaszSoftmax, FromLogitsPassesGradcheck) {
  const Tensor<uint8_t> labels = SmallLabels();
  const Tensor<double> x = RandomNormal(Shape{2, 4, 2, 3}, 10, 0, 1.5);
  EXPECT_TRUE(GradCheck([&](const auto& in) { return LovaszSoftmax(in[0], labels); }, {x}));
}

// At a hard (one-hot) prediction the Lovasz extension equals the Jaccard loss: l_c = 1 - IoU_c.
TEST(LovaszSoftmax, EqualsOneMinusIoUAtHardPredictions) {
  // 1 x 3 x 1 x 6: predicted classes 0 0 1 1 2 0, ground truth 0 1 1 1 2 2.
  const std::vector<int> pred{0, 0, 1, 1, 2, 0};
  Tensor<uint8_t> labels(Shape{1, 1, 6}, std::vector<uint8_t>{0, 1, 1, 1, 2, 2});
  Tensor<double> p(Shape{1, 3, 1, 6});
  for (int i = 0; i < 6; ++i) p.at(0, pred[i], 0, i) = 1;
  // IoU: class 0 {0} / {0,1,5} = 1/3, class 1 {2,3} / {1,2,3} = 2/3, class 2 {4} / {4,5} = 1/2.
  const double expected = ((1 - 1.0 / 3) + (1 - 2.0 / 3) + (1 - 0.5)) / 3;
  EXPECT_NEAR(LovaszSoftmaxFromProbabilities(p, labels)[0], expected, 1e-15);
}

TEST(LovaszSoftmax, NoKeptPixelIsZeroAndBadLabelsThrow) {
  Tensor<uint8_t> none(Shape{1, 1, 2}, std::vector<uint8_t>{255, 255});
  Var<double> x(RandomNormal(Shape{1, 3, 1, 2}, 2), true);
  const Var<double> loss = LovaszSoftmax(x, none);
  EXPECT_EQ(loss.value()[0], 0.0);
  Tensor<uint8_t> bad(Shape{1, 1, 2}, std::vector<uint8_t>{3, 0});
  EXPECT_THROW(LovaszSoftmax(x, bad), std::invalid_argument);
  Tape<double>::Current().Clear();
}

}  // namespace
}  // namespace flowclas
