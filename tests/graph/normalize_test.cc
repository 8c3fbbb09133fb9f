// L2 normalisation: gradchecks, float vs double, unit norms, the eps clamp and axis errors.
#include "graph/ops/normalize.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "tests/gradcheck.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

TEST(L2Normalize, PassesGradcheckAlongChannelsAndRows) {
  const Tensor<double> image = RandomNormal(Shape{2, 3, 2, 2}, 1);
  const Tensor<double> rows = RandomNormal(Shape{4, 5}, 2);
  auto channels = [](const auto& in) { return L2Normalize(in[0]); };
  auto last = [](const auto& in) { return L2Normalize(in[0], -1); };
  EXPECT_TRUE(GradCheck(channels, {image}));
  EXPECT_TRUE(GradCheck(last, {rows}));
  EXPECT_TRUE(GradCheck([](const auto& in) { return L2Normalize(in[0], 0); }, {rows}));
  EXPECT_TRUE(FloatMatchesDouble(channels, {image}));
  EXPECT_TRUE(FloatMatchesDouble(last, {rows}));
}

TEST(L2Normalize, GivesUnitNormsAlongTheAxis) {
  const Tensor<double> x = RandomNormal(Shape{2, 5, 3, 2}, 3);
  const Tensor<double> y = L2Normalize(x);
  for (int n = 0; n < 2; ++n)
    for (int h = 0; h < 3; ++h)
      for (int w = 0; w < 2; ++w) {
        double ss = 0;
        for (int c = 0; c < 5; ++c) ss += x.at(n, c, h, w) * x.at(n, c, h, w);
        for (int c = 0; c < 5; ++c)
          EXPECT_NEAR(y.at(n, c, h, w), x.at(n, c, h, w) / std::sqrt(ss), 1e-15);
      }
}

TEST(L2Normalize, ClampsTinyNormsToEps) {
  // Row 0 is zero and row 1 has norm 5e-13 < eps: both are divided by eps (y = x / 1e-12) and
  // their gradient is g / eps; row 2 is ordinary. This is torch.nn.functional.normalize.
  Tensor<double> x(Shape{3, 2}, std::vector<double>{0, 0, 3e-13, 4e-13, 3, 4});
  Var<double> v(x, true);
  const Var<double> y = L2Normalize(v);
  EXPECT_EQ(y.value()[0], 0.0);
  EXPECT_NEAR(y.value()[2], 0.3, 1e-12);
  EXPECT_NEAR(y.value()[5], 0.8, 1e-15);
  Tensor<double> g(Shape{3, 2}, std::vector<double>{1, 2, 1, 2, 1, 2});
  Backward(y, g);
  EXPECT_NEAR(v.grad()[0], 1e12, 1e-3);
  EXPECT_NEAR(v.grad()[3], 2e12, 1e-3);
  // Ordinary row: (g - y <g, y>) / ||x|| with y = (0.6, 0.8), <g, y> = 2.2.
  EXPECT_NEAR(v.grad()[4], (1 - 0.6 * 2.2) / 5, 1e-15);
  EXPECT_NEAR(v.grad()[5], (2 - 0.8 * 2.2) / 5, 1e-15);
}

TEST(L2Normalize, AxisErrorNamesTheOpAndShape) {
  Var<float> x(Tensor<float>(Shape{4, 5}));
  try {
    L2Normalize(x, 2);
    FAIL() << "expected an axis error";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("L2Normalize"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[4, 5]"), std::string::npos) << msg;
  }
}

}  // namespace
}  // namespace flowclas
