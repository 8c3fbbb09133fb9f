// Tensor: the zero-filled and the uninitialised constructors, handle semantics, Cast.
#include "graph/tensor.h"

#include <gtest/gtest.h>

#include "graph/scalar.h"

namespace flowclas {
namespace {

TEST(Tensor, UninitializedHasTheShapeAndOwnStorage) {
  auto t = Tensor<float>::Uninitialized(Shape{3, 4});
  EXPECT_TRUE(t.defined());
  EXPECT_EQ(t.shape(), (Shape{3, 4}));
  EXPECT_EQ(t.numel(), 12);
  for (int64_t i = 0; i < t.numel(); ++i) t[i] = static_cast<float>(i);
  const Tensor<float> copy = t.Clone();
  t[0] = 100.f;
  EXPECT_EQ(copy[0], 0.f);
  EXPECT_EQ(copy[11], 11.f);
  EXPECT_TRUE(t.unique());
}

TEST(Tensor, ShapeConstructorStillZeroFillsReusedMemory) {
  // Freed memory full of non-zeros is what malloc hands out next; only Uninitialized may keep it.
  const Shape shape{256, 1024};
  {
    auto dirty = Tensor<float>::Uninitialized(shape);
    dirty.Fill(7.f);
  }
  const Tensor<float> zeros(shape);
  for (int64_t i = 0; i < zeros.numel(); ++i) ASSERT_EQ(zeros[i], 0.f) << i;
  const Tensor<double> ones(Shape{5}, 1.0);
  for (int64_t i = 0; i < ones.numel(); ++i) EXPECT_EQ(ones[i], 1.0);
}

TEST(Tensor, UninitializedJetsStartAtZero) {
  using J = ceres::Jet<double, 8>;
  const auto t = Tensor<J>::Uninitialized(Shape{4});
  for (int64_t i = 0; i < t.numel(); ++i) {
    EXPECT_EQ(t[i].a, 0.0);
    EXPECT_EQ(t[i].v.squaredNorm(), 0.0);
  }
}

TEST(Tensor, CastConvertsEveryEntry) {
  Tensor<double> x(Shape{2, 3});
  for (int64_t i = 0; i < x.numel(); ++i) x[i] = 0.5 * static_cast<double>(i) - 1.0;
  const Tensor<float> y = Cast<float>(x);
  EXPECT_EQ(y.shape(), x.shape());
  for (int64_t i = 0; i < y.numel(); ++i) EXPECT_EQ(y[i], static_cast<float>(x[i]));
}

}  // namespace
}  // namespace flowclas
