// Cross-entropy with an ignore label: PyTorch's values and gradients, gradcheck, edge cases.
#include "losses/cross_entropy.h"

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
using testing::ShapeOf;
using testing::TensorOf;

template <typename T>
void ExpectMatchesTorch(double tol) {
  const auto& fx = JsonFixture("losses.json")["cross_entropy"];
  const Shape s = ShapeOf(fx["shape"]);
  const Tensor<uint8_t> labels = LabelsOf(fx["labels"], Shape{s[0], s[2], s[3]});
  Var<T> logits(TensorOf<T>(fx["logits"], s), true);
  const Var<T> loss = CrossEntropy(logits, labels);
  EXPECT_NEAR(loss.value()[0], fx["loss"].get<double>(), tol);
  Backward(loss);
  EXPECT_TRUE(AllClose(logits.grad(), fx["grad"], tol));
}

TEST(CrossEntropy, MatchesTorchInDouble) { ExpectMatchesTorch<double>(1e-12); }
TEST(CrossEntropy, MatchesTorchInFloat) { ExpectMatchesTorch<float>(2e-6); }

TEST(CrossEntropy, PassesGradcheckWithIgnoredPixels) {
  Tensor<uint8_t> labels(Shape{2, 2, 3}, std::vector<uint8_t>{0, 2, 1, 255, 2, 0,  //
                                                              1, 1, 255, 0, 2, 2});
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 3}, 5, 0, 2);
  const auto f = [&](const auto& in) { return CrossEntropy(in[0], labels); };
  EXPECT_TRUE(GradCheck(f, {x}));
  EXPECT_TRUE(testing::FloatMatchesDouble(f, {x}, 1e-5));
}

TEST(CrossEntropy, IgnoredPixelsGetNoGradientAndAllIgnoredIsZero) {
  Tensor<uint8_t> labels(Shape{1, 1, 2}, std::vector<uint8_t>{255, 1});
  Var<double> x(RandomNormal(Shape{1, 3, 1, 2}, 3), true);
  Backward(CrossEntropy(x, labels));
  for (int k = 0; k < 3; ++k) EXPECT_EQ(x.grad().at(0, k, 0, 0), 0.0);
  EXPECT_NE(x.grad().at(0, 1, 0, 1), 0.0);

  Tensor<uint8_t> none(Shape{1, 1, 2}, std::vector<uint8_t>{255, 255});
  Var<double> y(RandomNormal(Shape{1, 3, 1, 2}, 4), true);
  const Var<double> loss = CrossEntropy(y, none);
  EXPECT_EQ(loss.value()[0], 0.0);
  Backward(loss);
  if (y.has_grad()) {  // nothing flowed in, or zeros did
    for (int64_t i = 0; i < y.numel(); ++i) EXPECT_EQ(y.grad()[i], 0.0);
  }
}

TEST(CrossEntropy, RejectsLabelsOutsideTheClasses) {
  Tensor<uint8_t> labels(Shape{1, 1, 2}, std::vector<uint8_t>{254, 1});
  EXPECT_THROW(CrossEntropy(RandomNormal(Shape{1, 3, 1, 2}, 1), labels), std::invalid_argument);
  EXPECT_THROW(CrossEntropy(RandomNormal(Shape{1, 3, 2, 1}, 1), labels), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas
