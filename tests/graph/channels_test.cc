// Slice, Concat and Gather along an axis: values, gradchecks, float vs double, shape errors.
#include "graph/ops/channels.h"

#include <gtest/gtest.h>

#include <cstdint>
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
using testing::GradCheckOptions;
using testing::RandomNormal;

// x[n, c, h, w] = 1000 n + 100 c + 10 h + w, so every value names its position.
Tensor<double> Positions(const Shape& s) {
  Tensor<double> x(s);
  for (int64_t n = 0; n < s[0]; ++n)
    for (int64_t c = 0; c < s[1]; ++c)
      for (int64_t h = 0; h < s[2]; ++h)
        for (int64_t w = 0; w < s[3]; ++w) x.at(n, c, h, w) = 1000 * n + 100 * c + 10 * h + w;
  return x;
}

using testing::ExpectThrowsWith;

TEST(Channels, SliceAndConcatValues) {
  // Slices, concats and gathers copy values without arithmetic: bit equality throughout.
  const Tensor<double> x = Positions(Shape{2, 5, 2, 3});
  const Tensor<double> x2 = SliceChannels(x, 2, 5);
  ASSERT_EQ(x2.shape(), (Shape{2, 3, 2, 3}));
  for (int64_t n = 0; n < 2; ++n)
    for (int64_t c = 0; c < 3; ++c)
      for (int64_t h = 0; h < 2; ++h)
        for (int64_t w = 0; w < 3; ++w) EXPECT_EQ(x2.at(n, c, h, w), x.at(n, c + 2, h, w));
  const Tensor<double> b1 = SliceBatch(x, 1, 2);
  ASSERT_EQ(b1.shape(), (Shape{1, 5, 2, 3}));
  EXPECT_EQ(b1.at(0, 4, 1, 2), 1412);
  const Tensor<double> last = Slice(x, -1, 1, 2);
  ASSERT_EQ(last.shape(), (Shape{2, 5, 2, 1}));
  EXPECT_EQ(last.at(1, 3, 1, 0), 1311);

  // The coupling's split and merge is the identity, exactly.
  const Tensor<double> merged = ConcatChannels({SliceChannels(x, 0, 2), x2});
  ASSERT_EQ(merged.shape(), x.shape());
  for (int64_t i = 0; i < x.numel(); ++i) EXPECT_EQ(merged[i], x[i]);
  const Tensor<double> batch = ConcatBatch({SliceBatch(x, 1, 2), SliceBatch(x, 0, 1)});
  EXPECT_EQ(batch.at(0, 0, 0, 0), 1000);
  EXPECT_EQ(batch.at(1, 4, 1, 2), 412);
}

TEST(Channels, GatherValuesWithPermutationAndRepeats) {
  const Tensor<double> x = Positions(Shape{2, 4, 1, 2});
  const std::vector<int64_t> perm{2, 0, 3, 1};
  const Tensor<double> y = GatherChannels(x, perm);
  for (int64_t n = 0; n < 2; ++n)
    for (int64_t c = 0; c < 4; ++c)
      for (int64_t w = 0; w < 2; ++w) EXPECT_EQ(y.at(n, c, 0, w), x.at(n, perm[c], 0, w));
  const Tensor<double> r = GatherChannels(x, {3, 3, 0});
  ASSERT_EQ(r.shape(), (Shape{2, 3, 1, 2}));
  EXPECT_EQ(r.at(1, 1, 0, 1), 1301);

  // Repeated indices add up in the gradient: g_x[:, 3] gets two copies of g, g_x[:, 1:3] none.
  Var<double> v = Var<double>::Parameter(x.Clone());
  Backward(GatherChannels(v, {3, 3, 0}), Tensor<double>(Shape{2, 3, 1, 2}, 1.0));
  for (int64_t n = 0; n < 2; ++n) {
    EXPECT_EQ(v.grad().at(n, 0, 0, 0), 1);
    EXPECT_EQ(v.grad().at(n, 1, 0, 1), 0);
    EXPECT_EQ(v.grad().at(n, 2, 0, 0), 0);
    EXPECT_EQ(v.grad().at(n, 3, 0, 1), 2);
  }
}

TEST(Channels, SlicePassesGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{2, 5, 2, 2}, 1);
  auto channels = [](const auto& in) { return SliceChannels(in[0], 1, 4); };
  auto batch = [](const auto& in) { return SliceBatch(in[0], 1, 2); };
  auto width = [](const auto& in) { return Slice(in[0], 3, 1, 2); };
  EXPECT_TRUE(GradCheck(channels, {x}));
  EXPECT_TRUE(GradCheck(batch, {x}));
  EXPECT_TRUE(GradCheck(width, {x}));
  EXPECT_TRUE(FloatMatchesDouble(channels, {x}));
  EXPECT_TRUE(FloatMatchesDouble(width, {x}));
}

TEST(Channels, OverlappingSlicesOfOneInputAccumulate) {
  // Both slices write into the same gradient buffer; the overlap gets both contributions.
  auto f = [](const auto& in) {
    return Mul(SliceChannels(in[0], 0, 3), SliceChannels(in[0], 1, 4));
  };
  const Tensor<double> x = RandomNormal(Shape{2, 4, 2, 2}, 2);
  EXPECT_TRUE(GradCheck(f, {x}));
  EXPECT_TRUE(FloatMatchesDouble(f, {x}));
}

TEST(Channels, ConcatPassesGradcheck) {
  const Tensor<double> a = RandomNormal(Shape{2, 1, 2, 2}, 3),
                       b = RandomNormal(Shape{2, 3, 2, 2}, 4),
                       c = RandomNormal(Shape{2, 2, 2, 2}, 5);
  auto channels = [](const auto& in) { return ConcatChannels({in[0], in[1], in[2]}); };
  EXPECT_TRUE(GradCheck(channels, {a, b, c}));
  EXPECT_TRUE(FloatMatchesDouble(channels, {a, b, c}));
  // An input that needs no gradient (a frozen feature map) is skipped in backward.
  GradCheckOptions opts;
  opts.differentiable = {true, false, true};
  EXPECT_TRUE(GradCheck(channels, {a, b, c}, opts));

  const Tensor<double> p = RandomNormal(Shape{1, 3, 2, 2}, 6),
                       q = RandomNormal(Shape{2, 3, 2, 2}, 7);
  auto batch = [](const auto& in) { return ConcatBatch({in[0], in[1]}); };
  EXPECT_TRUE(GradCheck(batch, {p, q}));
  EXPECT_TRUE(FloatMatchesDouble(batch, {p, q}));
  const Tensor<double> m = RandomNormal(Shape{3, 2}, 8), n = RandomNormal(Shape{3, 4}, 9);
  auto columns = [](const auto& in) { return Concat({in[0], in[1]}, -1); };
  EXPECT_TRUE(GradCheck(columns, {m, n}));
}

TEST(Channels, SplitThenMergeWithScalingPassesGradcheck) {
  // The affine coupling's data flow: split, transform the second half by the first, merge.
  auto coupling = [](const auto& in) {
    const auto x1 = SliceChannels(in[0], 0, 2);
    const auto x2 = SliceChannels(in[0], 2, 5);
    const auto s = SliceChannels(GatherChannels(x1, {0, 1, 0}), 0, 3);
    return ConcatChannels({x1, Add(Mul(x2, s), x2)});
  };
  const Tensor<double> x = RandomNormal(Shape{1, 5, 2, 2}, 10);
  EXPECT_TRUE(GradCheck(coupling, {x}));
  EXPECT_TRUE(FloatMatchesDouble(coupling, {x}));
}

TEST(Channels, GatherPassesGradcheck) {
  const Tensor<double> x = RandomNormal(Shape{2, 4, 2, 2}, 11);
  auto perm = [](const auto& in) { return GatherChannels(in[0], {2, 0, 3, 1}); };
  auto repeats = [](const auto& in) { return GatherChannels(in[0], {1, 1, 3, 1, 0}); };
  auto rows = [](const auto& in) { return Gather(in[0], 0, {1, 0, 1}); };
  EXPECT_TRUE(GradCheck(perm, {x}));
  EXPECT_TRUE(GradCheck(repeats, {x}));
  EXPECT_TRUE(GradCheck(rows, {x}));
  EXPECT_TRUE(FloatMatchesDouble(perm, {x}));
  EXPECT_TRUE(FloatMatchesDouble(repeats, {x}));
}

TEST(Channels, LabelMapsSplitAndMerge) {
  Tensor<uint8_t> labels(Shape{4, 2, 3});
  for (int64_t i = 0; i < labels.numel(); ++i) labels[i] = static_cast<uint8_t>(i == 5 ? 254 : i);
  const Tensor<uint8_t> mix = SliceBatch(labels, 0, 2), out = SliceBatch(labels, 2, 4);
  EXPECT_EQ(mix[5], 254);
  EXPECT_EQ(out[0], 12);
  const Tensor<uint8_t> back = ConcatBatch({mix, out});
  for (int64_t i = 0; i < labels.numel(); ++i) EXPECT_EQ(back[i], labels[i]);
}

TEST(Channels, ShapeErrorsNameOpAndShapes) {
  const Tensor<float> x(Shape{2, 4, 3, 3});
  const Var<float> v(x);
  ExpectThrowsWith([&] { SliceChannels(v, 2, 5); }, {"Slice", "[2, 5)", "[2, 4, 3, 3]"});
  ExpectThrowsWith([&] { SliceChannels(x, 3, 2); }, {"Slice", "[2, 4, 3, 3]"});
  ExpectThrowsWith([&] { Slice(x, 4, 0, 1); }, {"Slice", "axis 4", "[2, 4, 3, 3]"});
  const Var<float> w(Tensor<float>(Shape{2, 4, 3, 2}));
  ExpectThrowsWith([&] { ConcatChannels({v, w}); }, {"Concat", "[2, 4, 3, 3]", "[2, 4, 3, 2]"});
  ExpectThrowsWith(
      [&] {
        ConcatChannels({x, Tensor<float>(Shape{2, 4, 3})});
      },
      {"Concat", "[2, 4, 3, 3]", "[2, 4, 3]"});
  ExpectThrowsWith([&] { ConcatBatch(std::vector<Var<float>>{}); }, {"Concat"});
  ExpectThrowsWith([&] { GatherChannels(v, {0, 4}); }, {"Gather", "index 4", "[2, 4, 3, 3]"});
  ExpectThrowsWith([&] { GatherChannels(x, {-1}); }, {"Gather", "index -1", "[2, 4, 3, 3]"});
}

TEST(Channels, SameResultForAnyThreadCount) {
  // Slices along the batch (one long row) and the channels, a concat of both, a gather with
  // repeats (whose backward adds rows together).
  const Tensor<double> x = RandomNormal(testing::LargeShape(), 11);
  testing::ExpectSameForAnyThreadCount([&] {
    return testing::ValueAndGrads({x}, [](const std::vector<Var<float>>& in) {
      const Var<float> a = Slice(in[0], 0, 1, 3), b = Slice(in[0], 1, 2, 10);
      const Var<float> g = Gather(in[0], 1, {3, 3, 0, 15, 7, 3, 1, 2});
      return Concat<float>({Slice(Concat<float>({a, Slice(in[0], 0, 0, 2)}, 1), 1, 0, 8), b, g}, 0);
    });
  });
}

}  // namespace
}  // namespace flowclas
