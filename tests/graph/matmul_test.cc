// MatMul: gradchecks for every transpose combination, float vs double, values, the threaded
// OpenBLAS path against the Eigen reference, shape errors.
#include "graph/ops/matmul.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <tuple>
#include <vector>

#include "graph/aligned_buffer.h"
#include "graph/ops/gemm.h"
#include "tests/gradcheck.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

// op(a) op(b) by the definition, for M x K and K x N operands stored as the flags say.
Tensor<double> NaiveMatMul(const Tensor<double>& a, const Tensor<double>& b, bool ta, bool tb) {
  const int64_t m = ta ? a.dim(1) : a.dim(0), k = ta ? a.dim(0) : a.dim(1),
                n = tb ? b.dim(0) : b.dim(1);
  Tensor<double> c(Shape{m, n});
  for (int64_t i = 0; i < m; ++i)
    for (int64_t j = 0; j < n; ++j) {
      double s = 0;
      for (int64_t l = 0; l < k; ++l)
        s += (ta ? a[l * m + i] : a[i * k + l]) * (tb ? b[j * k + l] : b[l * n + j]);
      c[i * n + j] = s;
    }
  return c;
}

class MatMulTranspose : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(MatMulTranspose, PassesGradcheckAndFloatMatchesDouble) {
  const auto [ta, tb] = GetParam();
  const Tensor<double> a = RandomNormal(ta ? Shape{4, 3} : Shape{3, 4}, 1);
  const Tensor<double> b = RandomNormal(tb ? Shape{5, 4} : Shape{4, 5}, 2);
  auto f = [ta = ta, tb = tb](const auto& in) { return MatMul(in[0], in[1], ta, tb); };
  EXPECT_TRUE(GradCheck(f, {a, b}));
  EXPECT_TRUE(FloatMatchesDouble(f, {a, b}));
}

TEST_P(MatMulTranspose, ThreadedBlasAndEigenMatchTheDefinition) {
  const auto [ta, tb] = GetParam();
  // Tall (split by rows) and wide (split by columns) results, both above the threading threshold.
  for (const auto& [m, k, n] :
       {std::tuple<int64_t, int64_t, int64_t>{301, 67, 45}, {37, 129, 263}}) {
    const Tensor<double> a = RandomNormal(ta ? Shape{k, m} : Shape{m, k}, 3);
    const Tensor<double> b = RandomNormal(tb ? Shape{n, k} : Shape{k, n}, 4);
    const Tensor<double> expected = NaiveMatMul(a, b, ta, tb);
    std::vector<GemmBackend> backends{GemmBackend::kEigen};
    if (BlasAvailable()) backends.push_back(GemmBackend::kBlas);
    for (GemmBackend backend : backends) {
      ScopedGemmBackend scoped(backend);
      const Tensor<double> c = MatMul(a, b, ta, tb);
      const Tensor<double> cf = Cast<double>(MatMul(Cast<float>(a), Cast<float>(b), ta, tb));
      ASSERT_EQ(c.shape(), expected.shape());
      for (int64_t i = 0; i < c.numel(); ++i) {
        ASSERT_NEAR(c[i], expected[i], 1e-11) << GemmBackendName(backend) << " entry " << i;
        ASSERT_NEAR(cf[i], expected[i], 1e-4) << GemmBackendName(backend) << " entry " << i;
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Flags, MatMulTranspose,
                         ::testing::Combine(::testing::Bool(), ::testing::Bool()));

TEST(MatMul, Values) {
  const Tensor<double> a(Shape{2, 3}, std::vector<double>{1, 2, 3, 4, 5, 6});
  const Tensor<double> b(Shape{3, 2}, std::vector<double>{7, 8, 9, 10, 11, 12});
  const Tensor<double> c = MatMul(a, b);
  // Small integers: every product and partial sum is exact in double, so any backend (Eigen,
  // OpenBLAS, any kernel width, order or FMA) gives these values bit for bit.
  const std::vector<double> expected{58, 64, 139, 154};
  ASSERT_EQ(c.shape(), (Shape{2, 2}));
  for (int i = 0; i < 4; ++i) EXPECT_EQ(c[i], expected[i]);
  // a a^T without materialising the transpose.
  const Tensor<double> gram = MatMul(a, a, false, true);
  const std::vector<double> expected_gram{14, 32, 32, 77};
  for (int i = 0; i < 4; ++i) EXPECT_EQ(gram[i], expected_gram[i]);
}

TEST(MatMul, GradientsAccumulateWhenAnOperandIsUsedTwice) {
  // y = x x^T uses x as both operands: g_x = (g + g^T) x.
  const Tensor<double> x = RandomNormal(Shape{3, 2}, 5);
  EXPECT_TRUE(GradCheck([](const auto& in) { return MatMul(in[0], in[0], false, true); }, {x}));
}

// What the thread-count promise rests on: a thread's block of C starts at another row (or
// column), so at another address mod 64, for each thread count, and an element must not change
// with that. So a product's bits may depend on the shapes and the backend, never on where its
// operands lie: each of A, B and C at 0 to 15 floats past a 64-byte boundary gives the bits of
// the aligned product. Shapes: tall, wide, a row, a column, and both transposes.
TEST(Gemm, ProductDoesNotDependOnWhereItsOperandsLie) {
  struct Case {
    int64_t m, n, k;
    bool ta, tb;
  };
  const Case cases[] = {{301, 45, 67, false, false},
                        {37, 263, 129, true, false},
                        {1, 77, 130, false, true},
                        {130, 1, 77, true, true},
                        {64, 96, 128, false, false}};
  std::vector<GemmBackend> backends{GemmBackend::kEigen};
  if (BlasAvailable()) backends.push_back(GemmBackend::kBlas);
  for (GemmBackend backend : backends) {
    const ScopedGemmBackend scoped(backend);
    for (const Case& c : cases) {
      const Tensor<float> a = Cast<float>(RandomNormal(Shape{c.m * c.k}, 31));
      const Tensor<float> b = Cast<float>(RandomNormal(Shape{c.k * c.n}, 32));
      const int64_t lda = c.ta ? c.m : c.k, ldb = c.tb ? c.k : c.n;
      auto product = [&](int64_t oa, int64_t ob, int64_t oc) {
        AlignedBuffer<float> pa(oa + a.numel()), pb(ob + b.numel()), pc(oc + c.m * c.n);
        std::copy(a.data(), a.data() + a.numel(), pa.data() + oa);
        std::copy(b.data(), b.data() + b.numel(), pb.data() + ob);
        Gemm(c.ta, c.tb, c.m, c.n, c.k, pa.data() + oa, lda, pb.data() + ob, ldb, false,
             pc.data() + oc, c.n);
        return std::vector<float>(pc.begin() + oc, pc.end());
      };
      const std::vector<float> aligned = product(0, 0, 0);
      for (int64_t o = 1; o < 16; ++o)
        for (const auto& [oa, ob, oc] :
             {std::tuple{o, 0L, 0L}, {0L, o, 0L}, {0L, 0L, o}, {o, o, o}})
          ASSERT_TRUE(product(oa, ob, oc) == aligned)
              << GemmBackendName(backend) << " " << c.m << "x" << c.n << "x" << c.k << " ta "
              << c.ta << " tb " << c.tb << ", offsets (floats) " << oa << " " << ob << " " << oc;
    }
  }
}

TEST(MatMul, ShapeErrorNamesOpAndBothShapes) {
  Var<float> a(Tensor<float>(Shape{3, 4}));
  Var<float> b(Tensor<float>(Shape{5, 6}));
  try {
    MatMul(a, b);
    FAIL() << "expected a shape error";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    EXPECT_NE(msg.find("MatMul"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[3, 4]"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[5, 6]"), std::string::npos) << msg;
  }
  EXPECT_THROW(MatMul(a, Var<float>(Tensor<float>(Shape{2, 4, 1}))), std::invalid_argument);
  EXPECT_NO_THROW(MatMul(a, Var<float>(Tensor<float>(Shape{6, 4})), false, true));
}

}  // namespace
}  // namespace flowclas
