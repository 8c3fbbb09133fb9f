// Element-wise arithmetic with broadcasting: gradchecks, float vs double, shape errors.
#include "graph/ops/elementwise.h"

#include <gtest/gtest.h>

#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;
using testing::RandomUniform;

struct BinaryCase {
  Shape a, b;
};

void PrintTo(const BinaryCase& c, std::ostream* os) {
  *os << c.a.ToString() << " with " << c.b.ToString();
}

class BinaryBroadcast : public ::testing::TestWithParam<BinaryCase> {};

TEST_P(BinaryBroadcast, AllFourOpsPassGradcheck) {
  const auto [sa, sb] = GetParam();
  const Tensor<double> a = RandomNormal(sa, 1), b = RandomUniform(sb, 2, 0.5, 2.0);
  EXPECT_TRUE(GradCheck([](const auto& in) { return Add(in[0], in[1]); }, {a, b}));
  EXPECT_TRUE(GradCheck([](const auto& in) { return Sub(in[0], in[1]); }, {a, b}));
  EXPECT_TRUE(GradCheck([](const auto& in) { return Mul(in[0], in[1]); }, {a, b}));
  EXPECT_TRUE(GradCheck([](const auto& in) { return Div(in[0], in[1]); }, {a, b}));
  EXPECT_TRUE(FloatMatchesDouble(
      [](const auto& in) { return Sub(Mul(in[0], in[1]), Div(Add(in[0], in[1]), in[1])); }, {a, b}));
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, BinaryBroadcast,
    ::testing::Values(BinaryCase{Shape{2, 3, 2, 2}, Shape{2, 3, 2, 2}},   // same shape
                      BinaryCase{Shape{2, 3, 2, 2}, Shape{1, 3, 1, 1}},   // per-channel
                      BinaryCase{Shape{1, 3, 1, 1}, Shape{2, 3, 2, 2}},   // broadcast on the left
                      BinaryCase{Shape{2, 1, 2, 3}, Shape{2, 4, 1, 3}},   // both stretched
                      BinaryCase{Shape{4, 3}, Shape{3}},                  // rank alignment
                      BinaryCase{Shape{2, 3, 2, 2}, Shape{1}}));          // scalar

TEST(Elementwise, ScalarOpsPassGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 2}, 3);
  EXPECT_TRUE(GradCheck([](const auto& in) { return AddScalar(in[0], 0.7); }, {x}));
  EXPECT_TRUE(GradCheck([](const auto& in) { return MulScalar(in[0], -1.3); }, {x}));
  EXPECT_TRUE(FloatMatchesDouble([](const auto& in) { return MulScalar(AddScalar(in[0], 0.7), -1.3); }, {x}));
}

TEST(Elementwise, BroadcastValues) {
  Tensor<double> a(Shape{2, 1}, std::vector<double>{1, 2});
  Tensor<double> b(Shape{1, 3}, std::vector<double>{10, 20, 30});
  const Tensor<double> y = Add(a, b);
  ASSERT_EQ(y.shape(), (Shape{2, 3}));
  const std::vector<double> expected{11, 21, 31, 12, 22, 32};
  for (int i = 0; i < 6; ++i) EXPECT_EQ(y[i], expected[i]);  // sums of small integers: exact
}

TEST(Elementwise, ShapeErrorNamesOpAndBothShapes) {
  Var<float> a(Tensor<float>(Shape{2, 3, 4, 4}));
  Var<float> b(Tensor<float>(Shape{2, 5, 4, 4}));
  try {
    Mul(a, b);
    FAIL() << "expected a shape error";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("Mul"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[2, 3, 4, 4]"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[2, 5, 4, 4]"), std::string::npos) << msg;
  }
}

TEST(Elementwise, SameResultForAnyThreadCount) {
  // The same-shape and both broadcast paths forward; SumToShape split along C and along B back.
  const Shape big = testing::LargeShape();
  testing::ExpectSameForAnyThreadCount([&] {
    return testing::ValueAndGrads(
        {RandomNormal(big, 1), RandomNormal(Shape{1, big[1], 1, 1}, 2), RandomNormal(big, 3),
         RandomNormal(Shape{big[0], 1, big[2], big[3]}, 4)},
        [](const std::vector<Var<float>>& in) {
          return Sub(Mul(Add(in[0], in[1]), in[2]), MulScalar(in[3], 0.5));
        });
  });
}

}  // namespace
}  // namespace flowclas
