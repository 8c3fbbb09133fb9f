// Global gradient-norm clipping, torch.nn.utils.clip_grad_norm_ semantics.
#include "optim/clip.h"

#include <gtest/gtest.h>

#include <cmath>

namespace flowclas {
namespace {

TEST(ClipGradNorm, ScalesAllGradientsByOneFactor) {
  Var<double> a = Var<double>::Parameter(Tensor<double>(Shape{2}), "a");
  Var<double> b = Var<double>::Parameter(Tensor<double>(Shape{1}), "b");
  a.GradBuffer()[0] = 3;
  a.GradBuffer()[1] = 0;
  b.GradBuffer()[0] = 4;  // global norm 5
  const double n = ClipGradNorm<double>({a, b}, 1.0);
  EXPECT_DOUBLE_EQ(n, 5.0);  // sqrt(25), correctly rounded: exact
  // The code forms max_norm / (norm + 1e-6) and multiplies: the same roundings as here.
  const double c = 1.0 / (5.0 + 1e-6);
  EXPECT_DOUBLE_EQ(a.grad()[0], 3 * c);
  EXPECT_DOUBLE_EQ(b.grad()[0], 4 * c);
}

TEST(ClipGradNorm, LeavesSmallGradientsAlone) {
  Var<float> a = Var<float>::Parameter(Tensor<float>(Shape{2}, 0.1f), "a");
  a.GradBuffer().Fill(0.1f);
  Var<float> no_grad = Var<float>::Parameter(Tensor<float>(Shape{2}), "unused");
  EXPECT_NEAR(ClipGradNorm<float>({a, no_grad}, 1.0), std::sqrt(0.02), 1e-7);
  EXPECT_FLOAT_EQ(a.grad()[0], 0.1f);  // not scaled: the value it was given
  EXPECT_FALSE(no_grad.has_grad());
}

}  // namespace
}  // namespace flowclas
