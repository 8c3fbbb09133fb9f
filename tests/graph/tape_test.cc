// Tape semantics: accumulation, reverse order, retained tapes, no-grad scopes, seeds.
#include "graph/tape.h"

#include <gtest/gtest.h>

#include <utility>
#include <vector>

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"

namespace flowclas {
namespace {

Var<double> Scalar(double v, bool requires_grad) {
  return Var<double>(Tensor<double>(Shape{1}, v), requires_grad);
}

TEST(Tape, ValueUsedTwiceGetsBothContributions) {
  Var<double> a = Scalar(3.0, true);
  Var<double> b = Add(a, a);  // b = 2a
  Var<double> c = Mul(b, b);  // c = 4a^2, dc/da = 8a = 24
  Backward(c);
  ASSERT_TRUE(a.has_grad());
  EXPECT_DOUBLE_EQ(a.grad()[0], 24.0);  // small integers all the way: exact
}

TEST(Tape, GradientsAccumulateAcrossBackwardCalls) {
  Var<double> a = Scalar(2.0, true);
  Backward(Square(a));
  Backward(Square(a));  // a second graph over the same leaf adds to its gradient
  EXPECT_DOUBLE_EQ(a.grad()[0], 8.0);  // 4 + 4, exact
}

TEST(Tape, RetainedTapeGivesTheSameResultAfterClearingGrads) {
  Var<double> a(Tensor<double>(Shape{3}, std::vector<double>{0.5, -1.0, 2.0}), true);
  Var<double> y = Mul(Exp(a), Add(a, a));
  Tensor<double> seed(Shape{3}, std::vector<double>{1.0, 2.0, 3.0});
  Backward(y, seed, {.retain_tape = true});
  const Tensor<double> first = a.grad().Clone();
  a.ZeroGrad();
  Backward(y, seed, {.retain_tape = true});
  // The same closures on the same saved values, in the same order: the same bits.
  for (int i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(a.grad()[i], first[i]);
  // d/da [e^a * 2a] = 2 e^a (1 + a)
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(first[i], seed[i] * 2 * std::exp(a.value()[i]) * (1 + a.value()[i]), 1e-12);
  Tape<double>::Current().Clear();
}

TEST(Tape, BackwardWithoutRetainClearsTheTape) {
  Var<double> a = Scalar(1.5, true);
  Var<double> y = Tanh(Mul(a, a));
  EXPECT_EQ(Tape<double>::Current().size(), 2u);
  Backward(y);
  EXPECT_EQ(Tape<double>::Current().size(), 0u);
}

TEST(Tape, NoGradScopeRecordsNothing) {
  Var<double> a = Scalar(1.0, true);
  Var<double> y;
  {
    NoGradScope no_grad;
    y = Exp(Mul(a, a));
  }
  EXPECT_EQ(Tape<double>::Current().size(), 0u);
  EXPECT_FALSE(y.requires_grad());
  EXPECT_NEAR(y.value()[0], std::exp(1.0), 1e-15);
  EXPECT_THROW(Backward(y), std::invalid_argument);
}

TEST(Tape, ConstantsAreNotRecorded) {
  Var<double> x = Scalar(2.0, false);
  Var<double> y = Exp(Add(x, x));
  EXPECT_FALSE(y.requires_grad());
  EXPECT_EQ(Tape<double>::Current().size(), 0u);
}

TEST(Tape, OnlyPathsToTheRootContribute) {
  Var<double> a = Scalar(2.0, true);
  Var<double> unused = Exp(a);  // recorded, but not an ancestor of y
  Var<double> y = MulScalar(a, 3.0);
  Backward(y);
  EXPECT_DOUBLE_EQ(a.grad()[0], 3.0);
  EXPECT_FALSE(unused.has_grad());
}

TEST(Tape, NonScalarRootNeedsASeed) {
  Var<double> a(Tensor<double>(Shape{2}, 1.0), true);
  Var<double> y = Exp(a);
  try {
    Backward(y);
    FAIL() << "expected an error";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("seed"), std::string::npos) << e.what();
  }
  Tape<double>::Current().Clear();
}

TEST(Tape, FloatAndDoubleTapesAreSeparate) {
  Var<float> f(Tensor<float>(Shape{1}, 1.f), true);
  Var<double> d = Scalar(1.0, true);
  Var<float> yf = Exp(f);
  Var<double> yd = Exp(d);
  EXPECT_EQ(Tape<float>::Current().size(), 1u);
  EXPECT_EQ(Tape<double>::Current().size(), 1u);
  Backward(yf);
  Backward(yd);
  EXPECT_NEAR(f.grad()[0], std::exp(1.0), 1e-6);
  EXPECT_NEAR(d.grad()[0], std::exp(1.0), 1e-15);
}

TEST(Tape, TapeScopeRunsANestedBackwardInsideABackwardClosure) {
  // y = a * 3 through a custom op whose backward recomputes a * a on a scoped tape and runs its
  // own reverse pass: a gets d(a*a)/da * g = 2a * g from the nested pass, the outer tape is intact.
  Var<double> a = Scalar(2.0, true);
  Var<double> b = Scalar(5.0, true);
  Var<double> y(Tensor<double>(Shape{1}, 4.0));
  Record(y, [a](const Tensor<double>& g) {
    TapeScope<double> scope;
    EXPECT_EQ(Tape<double>::Current().size(), 0u);
    Var<double> again = Mul(a, a);
    EXPECT_EQ(Tape<double>::Current().size(), 1u);
    Backward(again, g);
  });
  Var<double> z = Mul(y, b);  // dz/dy = 5, dz/db = y = 4
  EXPECT_EQ(Tape<double>::Current().size(), 2u);
  {
    TapeScope<double> scope;
    EXPECT_EQ(Tape<double>::Current().size(), 0u);
  }
  EXPECT_EQ(Tape<double>::Current().size(), 2u);
  Backward(z);
  EXPECT_DOUBLE_EQ(a.grad()[0], 2 * 2.0 * 5.0);  // small integers: exact
  EXPECT_DOUBLE_EQ(b.grad()[0], 4.0);
  EXPECT_EQ(Tape<double>::Current().size(), 0u);
}

TEST(Tape, AfterEntryRunsAfterEachOuterEntryOnlyWithEverythingItAccumulated) {
  // z = (a * a) * b through a custom op whose backward runs a nested pass (as the flow's
  // invertible backward does): the hook sees the outer entries only, each one finished.
  Var<double> a = Scalar(2.0, true);
  Var<double> b = Scalar(5.0, true);
  Var<double> unused = Scalar(1.0, true);
  Var<double> y(Tensor<double>(Shape{1}, 4.0));
  Record(y, [a](const Tensor<double>& g) {
    TapeScope<double> scope;
    Backward(Mul(a, a), g);  // one nested entry, two contributions to a
  });
  Var<double> z = Mul(y, b);
  Mul(unused, b);  // an entry that does not lead to z: skipped, no call
  std::vector<std::pair<int64_t, int64_t>> seen;  // (a, b) accumulations at each call
  Backward(z, {.after_entry = [&] { seen.push_back({a.accumulations(), b.accumulations()}); }});
  // Entries run in reverse: z = y * b (b gets its one contribution), then y's closure.
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], std::make_pair(int64_t(0), int64_t(1)));
  EXPECT_EQ(seen[1], std::make_pair(int64_t(2), int64_t(1)));
  EXPECT_EQ(unused.accumulations(), 0);
  EXPECT_DOUBLE_EQ(a.grad()[0], 2 * 2.0 * 5.0);  // small integers: exact
}

TEST(Tape, AccumulationsCountEveryWriteIntoAGradientAndSurviveZeroGrad) {
  Var<double> a = Scalar(3.0, true);
  Backward(Add(a, a));  // two contributions
  EXPECT_EQ(a.accumulations(), 2);
  a.GradBuffer()[0] += 1;  // the other way into a gradient
  EXPECT_EQ(a.accumulations(), 3);
  a.ZeroGrad();
  EXPECT_EQ(a.accumulations(), 3);
}

}  // namespace
}  // namespace flowclas
