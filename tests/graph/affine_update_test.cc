// The fused affine-coupling update (graph/ops/affine_update.h): its gradient against jets and
// finite differences, its values against the same update composed of separate ops, float against
// double, the two-output record (either output alone), thread counts and shape errors.

#include "graph/ops/affine_update.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "graph/ops/channels.h"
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

struct Case {
  SoftClampKind kind;
  bool inverse;
  std::string Name() const {
    return std::string(kind == SoftClampKind::kTanh ? "tanh" : "tanh-scaled") +
           (inverse ? ", inverse" : ", forward");
  }
};

const Case kCases[] = {{SoftClampKind::kTanh, false},
                       {SoftClampKind::kTanh, true},
                       {SoftClampKind::kTanhScaled, false},
                       {SoftClampKind::kTanhScaled, true}};

// y and logdet side by side along the channels, so that one cotangent checks both.
template <typename X>
X Joint(const X& x, const X& a, const Case& c) {
  auto [y, logdet] = AffineUpdate(x, a, AffineUpdateOptions{{1.5, c.kind}, c.inverse});
  return ConcatChannels({y, logdet});
}

// The same update from separate ops, as the coupling was written before it was fused.
template <typename X>
X Composed(const X& x, const X& a, const Case& c) {
  const int64_t C = x.shape()[1], c1 = C - C / 2, c2 = C / 2;
  const X x1 = SliceChannels(x, 0, c1), x2 = SliceChannels(x, c1, C);
  const X r = SliceChannels(a, 0, c2), t = SliceChannels(a, c2, 2 * c2);
  const X s = c.kind == SoftClampKind::kTanh ? SoftClamp(r, 1.5) : SoftClampScaled(r, 1.5);
  const X y2 = c.inverse ? Mul(Sub(x2, t), Exp(MulScalar(s, -1.0))) : Add(Mul(x2, Exp(s)), t);
  const X logdet = Sum(s, {1}, /*keepdim=*/true);
  return ConcatChannels({x1, y2, c.inverse ? MulScalar(logdet, -1.0) : logdet});
}

TEST(AffineUpdate, PassesGradcheckForBothClampsBothDirections) {
  // C = 5: C1 = 3, C2 = 2 (odd channel counts split as the coupling does).
  const std::vector<Tensor<double>> in{RandomNormal(Shape{2, 5, 2, 3}, 1),
                                       RandomNormal(Shape{2, 4, 2, 3}, 2, 0, 1.5)};
  for (const Case& c : kCases) {
    auto f = [&c](const auto& v) { return Joint(v[0], v[1], c); };
    EXPECT_TRUE(GradCheck(f, in)) << c.Name();
    EXPECT_TRUE(testing::FloatMatchesDouble(f, in)) << c.Name();
  }
}

TEST(AffineUpdate, EqualsTheUpdateComposedOfSeparateOps) {
  // More pixels than one block (512) and a ragged last block, in double and in float (where the
  // float path uses Eigen's vectorised tanh and exp).
  const Tensor<double> x = RandomNormal(Shape{2, 6, 20, 31}, 3);
  const Tensor<double> a = RandomNormal(Shape{2, 6, 20, 31}, 4, 0, 2);
  for (const Case& c : kCases) {
    const Tensor<double> fused = Joint(x, a, c), composed = Composed(x, a, c);
    const Tensor<float> fused_f = Joint(Cast<float>(x), Cast<float>(a), c);
    ASSERT_EQ(fused.shape(), composed.shape());
    for (int64_t i = 0; i < fused.numel(); ++i) {
      ASSERT_NEAR(fused[i], composed[i], 1e-12 * (1 + std::abs(composed[i]))) << c.Name() << i;
      ASSERT_NEAR(fused_f[i], composed[i], 2e-6 * (1 + std::abs(composed[i]))) << c.Name() << i;
    }
  }
}

TEST(AffineUpdate, EitherOutputAloneGetsItsGradient) {
  // The op has two outputs recorded as a pair (RecordPair): a loss of y alone, of logdet alone
  // and of both must give the gradients of the composed update.
  const Tensor<double> x = RandomNormal(Shape{1, 4, 3, 3}, 5);
  const Tensor<double> a = RandomNormal(Shape{1, 4, 3, 3}, 6);
  for (const Case& c : kCases)
    for (int use = 0; use < 3; ++use) {
      auto grads = [&](bool fused) {
        Var<double> vx(x.Clone(), true), va(a.Clone(), true);
        Var<double> y, logdet;
        if (fused) {
          std::tie(y, logdet) = AffineUpdate(vx, va, AffineUpdateOptions{{1.5, c.kind}, c.inverse});
        } else {
          const Var<double> joint = Composed(vx, va, c);
          y = SliceChannels(joint, 0, 4);
          logdet = SliceChannels(joint, 4, 5);
        }
        const Var<double> loss = use == 0   ? Sum(Square(y))
                                 : use == 1 ? Sum(Square(logdet))
                                            : Add(Sum(Square(y)), Sum(logdet));
        Backward(loss);
        return std::vector<Tensor<double>>{vx.grad(), va.grad()};
      };
      const auto fused = grads(true), composed = grads(false);
      for (int k = 0; k < 2; ++k)
        for (int64_t i = 0; i < fused[k].numel(); ++i)
          ASSERT_NEAR(fused[k][i], composed[k][i], 1e-12)
              << c.Name() << " loss " << use << " input " << k << " at " << i;
    }
}

TEST(AffineUpdate, SameResultForAnyThreadCount) {
  const Shape big = testing::LargeShape();
  const std::vector<Tensor<double>> args{RandomNormal(big, 7), RandomNormal(big, 8)};
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r;
    for (const Case& c : kCases)
      for (const Tensor<float>& t : testing::ValueAndGrads(
               args, [&c](const std::vector<Var<float>>& in) { return Joint(in[0], in[1], c); }))
        r.push_back(t);
    return r;
  });
}

TEST(AffineUpdate, ShapeErrorsNameTheOpAndTheShapes) {
  auto message = [](const Shape& x, const Shape& a) {
    return testing::ErrorOf<std::invalid_argument>(
        [&] { AffineUpdate(Tensor<float>(x), Tensor<float>(a), AffineUpdateOptions{}); });
  };
  std::string m = message(Shape{2, 5, 3, 3}, Shape{2, 5, 3, 3});
  EXPECT_NE(m.find("AffineUpdate: coefficients must be B x 2*C2 x H x W, C2 = 2"),
            std::string::npos)
      << m;
  m = message(Shape{2, 4, 3, 3}, Shape{2, 4, 3, 4});
  EXPECT_NE(m.find("[2, 4, 3, 4]"), std::string::npos) << m;
  m = message(Shape{2, 1, 3, 3}, Shape{2, 0, 3, 3});
  EXPECT_NE(m.find("C >= 2"), std::string::npos) << m;
  m = message(Shape{6, 4}, Shape{6, 4});
  EXPECT_NE(m.find("B x C x H x W"), std::string::npos) << m;
}

}  // namespace
}  // namespace flowclas
