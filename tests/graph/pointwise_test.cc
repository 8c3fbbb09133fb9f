// Pointwise functions: derivatives come from jets; check them against the tape and differences.
#include "graph/ops/pointwise.h"

#include <gtest/gtest.h>

#include <vector>

#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomUniform;

// Inputs away from kinks: |x| in [0.2, 2], both signs.
Tensor<double> SignedAwayFromZero(const Shape& shape, uint64_t seed) {
  Tensor<double> x = RandomUniform(shape, seed, 0.2, 2.0);
  for (int64_t i = 0; i < x.numel(); i += 2) x[i] = -x[i];
  return x;
}

#define POINTWISE_CASE(NAME, EXPR, INPUT)                                               \
  TEST(Pointwise, NAME) {                                                                \
    const Tensor<double> x = INPUT;                                                      \
    auto f = [](const auto& in) { return EXPR; };                                        \
    EXPECT_TRUE(GradCheck(f, {x}));                                                      \
    EXPECT_TRUE(FloatMatchesDouble(f, {x}));                                             \
  }

const Shape kShape{2, 3, 2, 2};
POINTWISE_CASE(Exp, Exp(in[0]), SignedAwayFromZero(kShape, 1))
POINTWISE_CASE(Log, Log(in[0]), RandomUniform(kShape, 2, 0.1, 3.0))
POINTWISE_CASE(Tanh, Tanh(in[0]), SignedAwayFromZero(kShape, 3))
POINTWISE_CASE(Sigmoid, Sigmoid(in[0]), SignedAwayFromZero(kShape, 4))
POINTWISE_CASE(Softplus, Softplus(in[0]), SignedAwayFromZero(kShape, 5))
POINTWISE_CASE(Relu, Relu(in[0]), SignedAwayFromZero(kShape, 6))
POINTWISE_CASE(Square, Square(in[0]), SignedAwayFromZero(kShape, 7))
POINTWISE_CASE(Sqrt, Sqrt(in[0]), RandomUniform(kShape, 8, 0.1, 3.0))
POINTWISE_CASE(Abs, Abs(in[0]), SignedAwayFromZero(kShape, 9))
POINTWISE_CASE(SoftClamp, SoftClamp(in[0], 2.0), SignedAwayFromZero(kShape, 10))
POINTWISE_CASE(SoftClampScaled, SoftClampScaled(in[0], 2.0), SignedAwayFromZero(kShape, 11))
#undef POINTWISE_CASE

TEST(Pointwise, StableForLargeArguments) {
  Tensor<double> x(Shape{2}, std::vector<double>{-800.0, 800.0});
  const Tensor<double> sp = Softplus(x), sg = Sigmoid(x);
  // Exact on any libm: e^-800 underflows to 0 in double, so the stable forms give 0, x and 1.
  EXPECT_EQ(sp[0], 0.0);
  EXPECT_EQ(sp[1], 800.0);
  EXPECT_EQ(sg[0], 0.0);
  EXPECT_EQ(sg[1], 1.0);
}

TEST(Pointwise, SoftClampsBoundTheScale) {
  Tensor<double> x(Shape{3}, std::vector<double>{-50.0, 0.0, 50.0});
  const Tensor<double> a = SoftClamp(x, 2.0), b = SoftClampScaled(x, 2.0);
  EXPECT_NEAR(a[0], -2.0, 1e-12);
  EXPECT_EQ(a[1], 0.0);
  EXPECT_NEAR(b[2], 2.0, 1e-12);
  // Slopes at zero: c for c tanh(x), 1 for c tanh(x / c).
  // At 0 exactly: tanh(0) = 0, so the slopes c (1 - 0) and (1 - 0) are exact.
  Var<double> v(Tensor<double>(Shape{1}, 0.0), true);
  Backward(SoftClamp(v, 2.0));
  EXPECT_DOUBLE_EQ(v.grad()[0], 2.0);
  v.ZeroGrad();
  Backward(SoftClampScaled(v, 2.0));
  EXPECT_DOUBLE_EQ(v.grad()[0], 1.0);
}

TEST(Pointwise, SameResultForAnyThreadCount) {
  const Tensor<double> x = testing::RandomNormal(testing::LargeShape(), 5);
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r = testing::ValueAndGrads(
        {x}, [](const std::vector<Var<float>>& in) { return Relu(Tanh(in[0])); });
    r.push_back(Softplus(Cast<float>(x)));  // the bare kernel
    return r;
  });
}

}  // namespace
}  // namespace flowclas
