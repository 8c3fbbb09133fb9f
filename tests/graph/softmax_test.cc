// Softmax and log-softmax: gradchecks along several axes, float vs double, values, stability.
#include "graph/ops/softmax.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

struct AxisCase {
  Shape shape;
  int axis;
};

void PrintTo(const AxisCase& c, std::ostream* os) {
  *os << c.shape.ToString() << " axis " << c.axis;
}

class SoftmaxAxes : public ::testing::TestWithParam<AxisCase> {};

TEST_P(SoftmaxAxes, BothPassGradcheckAndFloatMatchesDouble) {
  const auto [shape, axis] = GetParam();
  const Tensor<double> x = RandomNormal(shape, 1, 0, 2);
  auto soft = [axis = axis](const auto& in) { return Softmax(in[0], axis); };
  auto log_soft = [axis = axis](const auto& in) { return LogSoftmax(in[0], axis); };
  EXPECT_TRUE(GradCheck(soft, {x}));
  EXPECT_TRUE(GradCheck(log_soft, {x}));
  EXPECT_TRUE(FloatMatchesDouble(soft, {x}));
  EXPECT_TRUE(FloatMatchesDouble(log_soft, {x}));
}

INSTANTIATE_TEST_SUITE_P(Axes, SoftmaxAxes,
                         ::testing::Values(AxisCase{Shape{2, 3, 2, 2}, 1},  // NCHW channels
                                           AxisCase{Shape{4, 5}, -1},       // N x C rows
                                           AxisCase{Shape{3, 2, 2}, 0},     // outermost axis
                                           AxisCase{Shape{2, 2, 3}, 2}));   // innermost axis

TEST(Softmax, MatchesTheDefinition) {
  const Tensor<double> x = RandomNormal(Shape{2, 4, 3, 2}, 2);
  const Tensor<double> p = Softmax(x), lp = LogSoftmax(x);
  for (int n = 0; n < 2; ++n)
    for (int h = 0; h < 3; ++h)
      for (int w = 0; w < 2; ++w) {
        double z = 0;
        for (int c = 0; c < 4; ++c) z += std::exp(x.at(n, c, h, w));
        for (int c = 0; c < 4; ++c) {
          EXPECT_NEAR(p.at(n, c, h, w), std::exp(x.at(n, c, h, w)) / z, 1e-14);
          EXPECT_NEAR(lp.at(n, c, h, w), x.at(n, c, h, w) - std::log(z), 1e-14);
        }
      }
}

TEST(Softmax, LargeLogitsStayFinite) {
  Tensor<float> x(Shape{2, 3}, std::vector<float>{1000, 1001, 999, -1000, -1000, -1000});
  const Tensor<float> p = Softmax(x, -1), lp = LogSoftmax(x, -1);
  const double z = std::exp(-1.0) + 1 + std::exp(-2.0);
  EXPECT_NEAR(p[1], 1 / z, 1e-6);
  EXPECT_NEAR(lp[0], -1 - std::log(z), 1e-5);
  for (int i = 3; i < 6; ++i) {
    EXPECT_NEAR(p[i], 1.0 / 3, 1e-6);
    EXPECT_NEAR(lp[i], -std::log(3.0), 1e-5);
  }
}

TEST(Softmax, AxisErrorNamesTheOpAndShape) {
  Var<float> x(Tensor<float>(Shape{4, 5}));
  for (const std::string op : {"Softmax", "LogSoftmax"}) {
    try {
      op == "Softmax" ? Softmax(x, 2) : LogSoftmax(x, -3);
      ADD_FAILURE() << "expected an axis error from " << op;
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(op), std::string::npos) << msg;
      EXPECT_NE(msg.find("[4, 5]"), std::string::npos) << msg;
    }
  }
}

TEST(Softmax, SameResultForAnyThreadCount) {
  const Tensor<double> x = RandomNormal(testing::LargeShape(), 7);
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r = testing::ValueAndGrads(
        {x}, [](const std::vector<Var<float>>& in) { return Softmax(in[0], 1); });
    for (const Tensor<float>& t : testing::ValueAndGrads(
             {x}, [](const std::vector<Var<float>>& in) { return LogSoftmax(in[0], -1); }))
      r.push_back(t);
    return r;
  });
}

}  // namespace
}  // namespace flowclas
