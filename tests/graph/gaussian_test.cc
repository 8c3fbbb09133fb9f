// The fused diagonal-Gaussian log-density (graph/ops/gaussian.h): gradient against jets and
// finite differences, values against the density composed of separate ops, float against double,
// thread counts and shape errors.

#include "graph/ops/gaussian.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/reduce.h"
#include "tests/error_of.h"
#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::GradCheck;
using testing::RandomNormal;

TEST(GaussianLogDensity, PassesGradcheck) {
  const std::vector<Tensor<double>> in{RandomNormal(Shape{2, 3, 2, 3}, 1, 0.3, 1.2),
                                       RandomNormal(Shape{1, 3, 1, 1}, 2, 0, 0.5),
                                       RandomNormal(Shape{1, 3, 1, 1}, 3, 0, 0.4)};
  auto f = [](const auto& v) { return GaussianLogDensity(v[0], v[1], v[2]); };
  EXPECT_TRUE(GradCheck(f, in));
  EXPECT_TRUE(testing::FloatMatchesDouble(f, in));
}

TEST(GaussianLogDensity, EqualsTheDensityComposedOfSeparateOps) {
  // More pixels than one block (512), a ragged last block.
  const Tensor<double> z = RandomNormal(Shape{2, 5, 20, 31}, 4, 0.2, 1.5);
  const Tensor<double> mu = RandomNormal(Shape{1, 5, 1, 1}, 5);
  const Tensor<double> log_sigma = RandomNormal(Shape{1, 5, 1, 1}, 6, 0, 0.3);
  const Tensor<double> u = Mul(Sub(z, mu), Exp(MulScalar(log_sigma, -1.0)));
  const Tensor<double> composed =
      Sum(Sub(MulScalar(Square(u), -0.5), log_sigma), {1}, /*keepdim=*/true);
  const Tensor<double> fused = GaussianLogDensity(z, mu, log_sigma);
  ASSERT_EQ(fused.shape(), (Shape{2, 1, 20, 31}));
  for (int64_t i = 0; i < fused.numel(); ++i)
    ASSERT_NEAR(fused[i], composed[i], 1e-12 * (1 + std::abs(composed[i]))) << i;
}

TEST(GaussianLogDensity, SameResultForAnyThreadCount) {
  const Shape big = testing::LargeShape();
  const Shape param{1, big[1], 1, 1};
  const std::vector<Tensor<double>> args{RandomNormal(big, 7), RandomNormal(param, 8),
                                         RandomNormal(param, 9, 0, 0.3)};
  testing::ExpectSameForAnyThreadCount([&] {
    return testing::ValueAndGrads(args, [](const std::vector<Var<float>>& in) {
      return GaussianLogDensity(in[0], in[1], in[2]);
    });
  });
}

TEST(GaussianLogDensity, ShapeErrorsNameTheOpAndTheShapes) {
  auto message = [](const Shape& z, const Shape& mu, const Shape& ls) {
    return testing::ErrorOf<std::invalid_argument>(
        [&] { GaussianLogDensity(Tensor<float>(z), Tensor<float>(mu), Tensor<float>(ls)); });
  };
  std::string m = message(Shape{2, 3, 4, 4}, Shape{1, 4, 1, 1}, Shape{1, 3, 1, 1});
  EXPECT_NE(m.find("GaussianLogDensity: mu must be 1 x C x 1 x 1"), std::string::npos) << m;
  EXPECT_NE(m.find("[1, 4, 1, 1]"), std::string::npos) << m;
  m = message(Shape{2, 3, 4, 4}, Shape{1, 3, 1, 1}, Shape{3});
  EXPECT_NE(m.find("log_sigma must be 1 x C x 1 x 1"), std::string::npos) << m;
  m = message(Shape{6, 3}, Shape{1, 3, 1, 1}, Shape{1, 3, 1, 1});
  EXPECT_NE(m.find("z must be B x C x H x W"), std::string::npos) << m;
}

}  // namespace
}  // namespace flowclas
