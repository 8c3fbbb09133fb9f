// Sums, means and log-sum-exp: gradchecks, float vs double, values, stability and shape errors.
#include "graph/ops/reduce.h"

#include <gtest/gtest.h>

#include <functional>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

struct AxesCase {
  std::vector<int> axes;
  bool keepdim;
  Shape expected;  // output shape for an input of [2, 3, 2, 4]
};

void PrintTo(const AxesCase& c, std::ostream* os) {
  *os << "axes {";
  for (int a : c.axes) *os << a << ",";
  *os << "} keepdim " << c.keepdim;
}

class ReduceAxes : public ::testing::TestWithParam<AxesCase> {};

TEST_P(ReduceAxes, SumAndMeanPassGradcheckAndHaveTheRightShape) {
  const AxesCase c = GetParam();
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 4}, 1);
  auto sum = [&](const auto& in) { return Sum(in[0], c.axes, c.keepdim); };
  auto mean = [&](const auto& in) { return Mean(in[0], c.axes, c.keepdim); };
  EXPECT_EQ(Sum(x, c.axes, c.keepdim).shape(), c.expected);
  EXPECT_TRUE(GradCheck(sum, {x}));
  EXPECT_TRUE(GradCheck(mean, {x}));
  EXPECT_TRUE(FloatMatchesDouble(sum, {x}));
  EXPECT_TRUE(FloatMatchesDouble(mean, {x}));
}

INSTANTIATE_TEST_SUITE_P(
    Axes, ReduceAxes,
    ::testing::Values(AxesCase{{1}, false, Shape{2, 2, 4}}, AxesCase{{1}, true, Shape{2, 1, 2, 4}},
                      AxesCase{{-1}, false, Shape{2, 3, 2}},         // contiguous rows
                      AxesCase{{0, 2, 3}, true, Shape{1, 3, 1, 1}},  // per-channel statistics
                      AxesCase{{3, 0}, false, Shape{3, 2}},          // any order
                      AxesCase{{0, 1, 2, 3}, false, Shape{}},        // everything
                      AxesCase{{0, 1, 2, 3}, true, Shape{1, 1, 1, 1}}));

TEST(Reduce, FullReductionsGiveScalarsAndPassGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 2}, 2);
  EXPECT_EQ(Sum(x).shape(), Shape{});
  auto f = [](const auto& in) { return Mean(in[0]); };
  EXPECT_TRUE(GradCheck([](const auto& in) { return Sum(in[0]); }, {x}));
  EXPECT_TRUE(GradCheck(f, {x}));
  EXPECT_TRUE(FloatMatchesDouble(f, {x}));
  double expected = 0;
  for (int64_t i = 0; i < x.numel(); ++i) expected += x[i];
  EXPECT_NEAR(Sum(x)[0], expected, 1e-12);
  EXPECT_NEAR(Mean(x)[0], expected / 24, 1e-12);
}

TEST(Reduce, PerChannelSumMatchesLoops) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 4}, 3);
  const Tensor<double> y = Sum(x, {0, 2, 3}, /*keepdim=*/true);
  const Tensor<double> m = Mean(x, {0, 2, 3});
  for (int c = 0; c < 3; ++c) {
    double s = 0;
    for (int n = 0; n < 2; ++n)
      for (int h = 0; h < 2; ++h)
        for (int w = 0; w < 4; ++w) s += x.at(n, c, h, w);
    EXPECT_NEAR(y[c], s, 1e-12);
    EXPECT_NEAR(m[c], s / 16, 1e-12);
  }
}

TEST(Reduce, FloatSumsAccumulateInDouble) {
  // 2^20 copies of 0.1f: naive float accumulation stalls once the running sum dwarfs 0.1 and
  // ends several percent off; accumulating in double is exact to float rounding.
  const int64_t n = int64_t{1} << 20;
  const Tensor<float> x(Shape{4, n / 4}, 0.1f);
  const double exact = static_cast<double>(0.1f) * static_cast<double>(n);
  EXPECT_NEAR(Sum(x)[0], exact, exact * 1e-7);
  EXPECT_NEAR(Sum(x, {1})[2], exact / 4, exact * 1e-7);
}

TEST(Reduce, LogSumExpPassesGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 2}, 4, 0, 2);
  for (int axis : {1, -1, 0}) {
    for (bool keepdim : {false, true}) {
      auto f = [=](const auto& in) { return LogSumExp(in[0], axis, keepdim); };
      EXPECT_TRUE(GradCheck(f, {x})) << "axis " << axis << " keepdim " << keepdim;
      EXPECT_TRUE(FloatMatchesDouble(f, {x})) << "axis " << axis;
    }
  }
  EXPECT_EQ(LogSumExp(x, 1).shape(), (Shape{2, 2, 2}));
  EXPECT_EQ(LogSumExp(x, 1, true).shape(), (Shape{2, 1, 2, 2}));
}

TEST(Reduce, LogSumExpIsStable) {
  const double inf = std::numeric_limits<double>::infinity();
  Tensor<double> x(Shape{3, 2}, std::vector<double>{1000, 1000, -1000, -1001, -inf, -inf});
  const Tensor<double> y = LogSumExp(x, 1);
  EXPECT_NEAR(y[0], 1000 + std::log(2.0), 1e-12);
  EXPECT_NEAR(y[1], -1000 + std::log1p(std::exp(-1.0)), 1e-12);
  EXPECT_EQ(y[2], -inf);
  const Tensor<float> yf = LogSumExp(Cast<float>(x), 1);
  EXPECT_NEAR(yf[0], 1000 + std::log(2.0), 1e-3);
  EXPECT_TRUE(std::isfinite(yf[1]));
}

TEST(Reduce, ShapeErrorsNameTheOpAndShape) {
  Var<float> x(Tensor<float>(Shape{2, 3, 4, 4}));
  auto expect_error = [](auto fn, const std::string& op) {
    try {
      fn();
      ADD_FAILURE() << "expected an error from " << op;
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(op), std::string::npos) << msg;
      EXPECT_NE(msg.find("[2, 3, 4, 4]"), std::string::npos) << msg;
    }
  };
  expect_error([&] { Sum(x, {1, -3}); }, "Sum");  // the same axis twice
  expect_error([&] { Mean(x, {4}); }, "Mean");    // out of range
  expect_error([&] { Sum(x, {}); }, "Sum");       // nothing to reduce
  expect_error([&] { LogSumExp(x, -5); }, "LogSumExp");
}

TEST(Reduce, SameResultForAnyThreadCount) {
  // Sums split along the kept axis, a full (serial) sum, and LogSumExp's per-slice rows.
  const Tensor<double> x = RandomNormal(testing::LargeShape(), 6);
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r;
    for (const auto& op : std::vector<std::function<Var<float>(const Var<float>&)>>{
             [](const Var<float>& v) {
               return Sum(v, {0, 2, 3}, true);
             },
             [](const Var<float>& v) { return Mean(v, {1}); },
             [](const Var<float>& v) { return Mean(v); },
             [](const Var<float>& v) { return LogSumExp(v, 1); }}) {
      for (const Tensor<float>& t : testing::ValueAndGrads(
               {x}, [&](const std::vector<Var<float>>& in) { return op(in[0]); }))
        r.push_back(t);
    }
    return r;
  });
}

}  // namespace
}  // namespace flowclas
