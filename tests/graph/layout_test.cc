// Reshape, Transpose and the NCHW <-> pixel-rows layout: values, gradchecks, float vs double,
// shape errors.
#include "graph/ops/layout.h"

#include <gtest/gtest.h>

#include <functional>
#include <string>
#include <vector>

#include "graph/ops/elementwise.h"
#include "tests/expect_error.h"
#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

using testing::ExpectThrowsWith;

TEST(Layout, NchwToRowsIsPermuteThenReshape) {
  // Sizes that cross the 32 x 32 transpose tiles in both directions.
  const Shape s{2, 37, 5, 9};
  const Tensor<double> x = RandomNormal(s, 1);
  const Tensor<double> rows = NchwToRows(x);
  ASSERT_EQ(rows.shape(), (Shape{2 * 5 * 9, 37}));
  for (int64_t b = 0; b < s[0]; ++b)
    for (int64_t c = 0; c < s[1]; ++c)
      for (int64_t h = 0; h < s[2]; ++h)
        for (int64_t w = 0; w < s[3]; ++w)  // bit equality: a permutation copies, no arithmetic
          ASSERT_EQ(rows.at(0, 0, (b * s[2] + h) * s[3] + w, c), x.at(b, c, h, w));
  const Tensor<double> back = RowsToNchw(rows, 2, 5, 9);
  ASSERT_EQ(back.shape(), s);
  for (int64_t i = 0; i < x.numel(); ++i) ASSERT_EQ(back[i], x[i]);  // copies, no arithmetic
}

TEST(Layout, TransposeValues) {
  const Tensor<double> x = RandomNormal(Shape{33, 70}, 2);
  const Tensor<double> y = Transpose(x);
  ASSERT_EQ(y.shape(), (Shape{70, 33}));
  for (int64_t r = 0; r < 33; ++r)
    for (int64_t c = 0; c < 70; ++c)  // bit equality: a transpose copies, no arithmetic
      ASSERT_EQ(y.at(0, 0, c, r), x.at(0, 0, r, c));
}

TEST(Layout, ReshapeSharesStorage) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 2}, 3);
  const Tensor<double> y = Reshape(x, Shape{6, 4});
  EXPECT_TRUE(y.SharesStorageWith(x));
  EXPECT_EQ(y.shape(), (Shape{6, 4}));
  const Var<double> v = Var<double>::Parameter(x);
  EXPECT_TRUE(Reshape(v, Shape{24}).value().SharesStorageWith(x));
}

TEST(Layout, AllOpsPassGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 3}, 4);  // H != W catches swapped axes
  const Tensor<double> rows = RandomNormal(Shape{12, 3}, 5);
  const Tensor<double> m = RandomNormal(Shape{3, 5}, 6);
  auto to_rows = [](const auto& in) { return NchwToRows(in[0]); };
  auto to_nchw = [](const auto& in) { return RowsToNchw(in[0], 2, 2, 3); };
  auto transpose = [](const auto& in) { return Transpose(in[0]); };
  auto reshape = [](const auto& in) { return Reshape(in[0], Shape{4, 9}); };
  EXPECT_TRUE(GradCheck(to_rows, {x}));
  EXPECT_TRUE(GradCheck(to_nchw, {rows}));
  EXPECT_TRUE(GradCheck(transpose, {m}));
  EXPECT_TRUE(GradCheck(reshape, {x}));
  EXPECT_TRUE(FloatMatchesDouble(to_rows, {x}));
  EXPECT_TRUE(FloatMatchesDouble(to_nchw, {rows}));
  EXPECT_TRUE(FloatMatchesDouble(transpose, {m}));
  EXPECT_TRUE(FloatMatchesDouble(reshape, {x}));
}

TEST(Layout, CompositionsPassGradcheck) {
  // A per-pixel product in row layout and back, with the input used twice (gradients add up).
  auto round_trip = [](const auto& in) {
    const auto r = NchwToRows(in[0]);
    return Mul(RowsToNchw(Mul(r, r), 2, 2, 3), in[0]);
  };
  // The transpose of a view times another view of the same storage: every entry meets another.
  auto mixed_views = [](const auto& in) {
    const auto m = Reshape(in[0], Shape{4, 3});
    return Mul(Transpose(m), Reshape(in[0], Shape{3, 4}));
  };
  const Tensor<double> x = RandomNormal(Shape{2, 2, 2, 3}, 7), y = RandomNormal(Shape{2, 6}, 8);
  EXPECT_TRUE(GradCheck(round_trip, {x}));
  EXPECT_TRUE(GradCheck(mixed_views, {y}));
  EXPECT_TRUE(FloatMatchesDouble(round_trip, {x}));
  EXPECT_TRUE(FloatMatchesDouble(mixed_views, {y}));
}

TEST(Layout, ShapeErrorsNameOpAndShapes) {
  const Var<float> x(Tensor<float>(Shape{2, 3, 4, 4}));
  ExpectThrowsWith([&] { Reshape(x, Shape{5, 19}); }, {"Reshape", "[2, 3, 4, 4]", "[5, 19]"});
  ExpectThrowsWith([&] { Transpose(x); }, {"Transpose", "[2, 3, 4, 4]"});
  ExpectThrowsWith(
      [&] {
        NchwToRows(Var<float>(Tensor<float>(Shape{32, 3})));
      },
      {"NchwToRows", "[32, 3]"});
  ExpectThrowsWith(
      [&] {
        RowsToNchw(Var<float>(Tensor<float>(Shape{30, 3})), 2, 4, 4);
      },
      {"RowsToNchw", "2 x 4 x 4", "[30, 3]"});
  ExpectThrowsWith([&] { RowsToNchw(x, 2, 4, 4); }, {"RowsToNchw", "[2, 3, 4, 4]"});
}

TEST(Layout, SameResultForAnyThreadCount) {
  const Shape big = testing::LargeShape();
  const Tensor<double> x = RandomNormal(big, 12);
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r = testing::ValueAndGrads(
        {x}, [](const std::vector<Var<float>>& in) { return NchwToRows(in[0]); });
    r.push_back(Transpose(Cast<float>(x).Reshaped(Shape{big[0] * big[1], big[2] * big[3]})));
    return r;
  });
}

}  // namespace
}  // namespace flowclas
