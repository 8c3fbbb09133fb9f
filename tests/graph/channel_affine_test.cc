// The fused per-channel affine map (graph/ops/channel_affine.h): gradient against jets and finite
// differences in both directions, values against the composed ops, the inverse undoing the
// forward, thread counts and shape errors.

#include "graph/ops/channel_affine.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "tests/error_of.h"
#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::GradCheck;
using testing::RandomNormal;

std::vector<Tensor<double>> Inputs(const Shape& x, uint64_t seed) {
  const Shape param{1, x[1], 1, 1};
  return {RandomNormal(x, seed, 0.3, 1.2), RandomNormal(param, seed + 1, 0, 0.5),
          RandomNormal(param, seed + 2, 0, 0.4)};
}

TEST(ChannelAffine, PassesGradcheckBothDirections) {
  const std::vector<Tensor<double>> in = Inputs(Shape{2, 3, 2, 3}, 1);
  for (bool inverse : {false, true}) {
    auto f = [inverse](const auto& v) { return ChannelAffine(v[0], v[1], v[2], inverse); };
    EXPECT_TRUE(GradCheck(f, in)) << inverse;
    EXPECT_TRUE(testing::FloatMatchesDouble(f, in)) << inverse;
  }
}

TEST(ChannelAffine, EqualsTheComposedOpsAndTheInverseUndoesTheForward) {
  const std::vector<Tensor<double>> in = Inputs(Shape{2, 4, 5, 7}, 4);
  const Tensor<double>&x = in[0], &b = in[1], &ls = in[2];
  const Tensor<double> forward = ChannelAffine(x, b, ls, false);
  const Tensor<double> composed = Mul(Sub(x, b), Exp(MulScalar(ls, -1.0)));
  const Tensor<double> inverse_composed = Add(Mul(x, Exp(ls)), b);
  const Tensor<double> inverse = ChannelAffine(x, b, ls, true);
  const Tensor<double> round_trip = ChannelAffine(forward, b, ls, true);
  for (int64_t i = 0; i < x.numel(); ++i) {
    ASSERT_NEAR(forward[i], composed[i], 1e-14 * (1 + std::abs(composed[i]))) << i;
    ASSERT_NEAR(inverse[i], inverse_composed[i], 1e-14 * (1 + std::abs(inverse_composed[i]))) << i;
    ASSERT_NEAR(round_trip[i], x[i], 1e-13) << i;
  }
}

TEST(ChannelAffine, SameResultForAnyThreadCount) {
  const std::vector<Tensor<double>> args = Inputs(testing::LargeShape(), 7);
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r;
    for (bool inverse : {false, true})
      for (const Tensor<float>& t :
           testing::ValueAndGrads(args, [inverse](const std::vector<Var<float>>& in) {
             return ChannelAffine(in[0], in[1], in[2], inverse);
           }))
        r.push_back(t);
    return r;
  });
}

TEST(ChannelAffine, ShapeErrorsNameTheOpAndTheShapes) {
  auto message = [](const Shape& x, const Shape& b, const Shape& ls) {
    return testing::ErrorOf<std::invalid_argument>(
        [&] { ChannelAffine(Tensor<float>(x), Tensor<float>(b), Tensor<float>(ls), false); });
  };
  std::string m = message(Shape{2, 3, 4, 4}, Shape{1, 4, 1, 1}, Shape{1, 3, 1, 1});
  EXPECT_NE(m.find("ChannelAffine: shift must be 1 x C x 1 x 1"), std::string::npos) << m;
  EXPECT_NE(m.find("[1, 4, 1, 1]"), std::string::npos) << m;
  m = message(Shape{2, 3, 4, 4}, Shape{1, 3, 1, 1}, Shape{3});
  EXPECT_NE(m.find("log_scale must be 1 x C x 1 x 1"), std::string::npos) << m;
  m = message(Shape{6, 3}, Shape{1, 3, 1, 1}, Shape{1, 3, 1, 1});
  EXPECT_NE(m.find("x must be B x C x H x W"), std::string::npos) << m;
}

}  // namespace
}  // namespace flowclas
