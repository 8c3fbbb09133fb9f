// GatherRows: values, repeated rows in the gradient, gradcheck, float vs double, shape errors.
#include "graph/ops/gather_rows.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "graph/ops/elementwise.h"
#include "tests/gradcheck.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

TEST(GatherRows, PicksRows) {
  const Tensor<double> x = RandomNormal(Shape{6, 3}, 1);
  const std::vector<int64_t> idx{4, 0, 4, 5};
  const Tensor<double> y = GatherRows(x, idx);
  ASSERT_EQ(y.shape(), (Shape{4, 3}));
  for (int64_t k = 0; k < 4; ++k)
    for (int64_t c = 0; c < 3; ++c) EXPECT_EQ(y.at(0, 0, k, c), x.at(0, 0, idx[k], c));
  EXPECT_EQ(GatherRows(x, {}).shape(), (Shape{0, 3}));
}

TEST(GatherRows, RepeatedRowsAddUpInTheGradient) {
  Var<double> x = Var<double>::Parameter(RandomNormal(Shape{5, 2}, 2));
  Tensor<double> g(Shape{4, 2});
  for (int64_t i = 0; i < g.numel(); ++i) g[i] = i + 1;  // rows (1, 2), (3, 4), (5, 6), (7, 8)
  Backward(GatherRows(x, {3, 1, 3, 3}), g);
  const Tensor<double>& g_x = x.grad();
  // Sums of small integers: exact in any order.
  EXPECT_EQ(g_x.at(0, 0, 3, 0), 1 + 5 + 7);
  EXPECT_EQ(g_x.at(0, 0, 3, 1), 2 + 6 + 8);
  EXPECT_EQ(g_x.at(0, 0, 1, 0), 3);
  EXPECT_EQ(g_x.at(0, 0, 0, 1), 0);
  EXPECT_EQ(g_x.at(0, 0, 4, 0), 0);
}

TEST(GatherRows, PassesGradcheck) {
  // Anchors and a contrast set drawn from the same pixel vectors, as InfoNCE does, then compared.
  auto f = [](const auto& in) {
    return Mul(GatherRows(in[0], {0, 2, 5, 2}), GatherRows(in[0], {1, 1, 3, 4}));
  };
  const Tensor<double> x = RandomNormal(Shape{6, 4}, 3);
  EXPECT_TRUE(GradCheck(f, {x}));
  EXPECT_TRUE(FloatMatchesDouble(f, {x}));
  auto plain = [](const auto& in) { return GatherRows(in[0], {5, 0, 0}); };
  EXPECT_TRUE(GradCheck(plain, {x}));
  EXPECT_TRUE(FloatMatchesDouble(plain, {x}));
}

TEST(GatherRows, ShapeErrorsNameOpAndShape) {
  const Var<float> x(Tensor<float>(Shape{6, 4}));
  for (const std::vector<int64_t>& bad : {std::vector<int64_t>{0, 6}, std::vector<int64_t>{-1}}) {
    try {
      GatherRows(x, bad);
      ADD_FAILURE() << "expected a shape error";
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("GatherRows"), std::string::npos) << msg;
      EXPECT_NE(msg.find("[6, 4]"), std::string::npos) << msg;
    }
  }
  EXPECT_THROW(GatherRows(Var<float>(Tensor<float>(Shape{2, 3, 4})), {0}), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas
