// W = P L U and W^-1 from the LU factors (graph/ops/lu_weight.h): gradients against jets and
// finite differences, W against the dense product P L U, W^-1 W = I, float against double,
// thread counts and the errors.

#include "graph/ops/lu_weight.h"
#include "graph/ops/gemm.h"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <string>
#include <vector>

#include "tests/error_of.h"
#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::GradCheck;
using testing::RandomNormal;

// A permutation (C not a multiple of 3) and signs, neither of them trivial.
LuFixedFactors Fixed(int64_t c) {
  LuFixedFactors f;
  for (int64_t i = 0; i < c; ++i) {
    f.perm.push_back((3 * i + 1) % c);
    f.sign.push_back(i % 3 == 1 ? -1 : 1);
  }
  return f;
}

// l, u, log_s. The off-diagonal scale shrinks with C: a triangular matrix with O(1) random
// entries has an inverse that grows exponentially with C.
std::vector<Tensor<double>> Factors(int64_t c, uint64_t seed) {
  const double scale = 0.8 / std::sqrt(static_cast<double>(c));
  return {RandomNormal(Shape{c, c}, seed, 0, scale), RandomNormal(Shape{c, c}, seed + 1, 0, scale),
          RandomNormal(Shape{c}, seed + 2, 0, 0.3)};
}

Eigen::MatrixXd Dense(const Tensor<double>& t) {
  Eigen::MatrixXd m(t.dim(0), t.dim(1));
  for (int64_t i = 0; i < t.dim(0); ++i)
    for (int64_t j = 0; j < t.dim(1); ++j) m(i, j) = t[i * t.dim(1) + j];
  return m;
}

TEST(LuWeight, PassesGradcheckForwardAndInverse) {
  for (int64_t c : {4, 5}) {
    const LuFixedFactors fixed = Fixed(c);
    const std::vector<Tensor<double>> in = Factors(c, 10 * c);
    auto w = [&fixed](const auto& v) { return LuWeight(v[0], v[1], v[2], fixed); };
    auto w_inv = [&fixed](const auto& v) { return LuWeightInverse(v[0], v[1], v[2], fixed); };
    EXPECT_TRUE(GradCheck(w, in)) << c;
    EXPECT_TRUE(GradCheck(w_inv, in)) << c;
    EXPECT_TRUE(testing::FloatMatchesDouble(w, in)) << c;
    EXPECT_TRUE(testing::FloatMatchesDouble(w_inv, in)) << c;
  }
}

TEST(LuWeight, EqualsTheDenseProductAndTheInverseUndoesIt) {
  const int64_t c = 7;
  const LuFixedFactors fixed = Fixed(c);
  const std::vector<Tensor<double>> in = Factors(c, 3);
  Eigen::MatrixXd P = Eigen::MatrixXd::Zero(c, c), L = Eigen::MatrixXd::Identity(c, c),
                  U = Eigen::MatrixXd::Zero(c, c);
  for (int64_t i = 0; i < c; ++i) {
    P(i, fixed.perm[i]) = 1;
    for (int64_t j = 0; j < c; ++j) {
      if (j < i) L(i, j) = in[0][i * c + j];
      if (j > i) U(i, j) = in[1][i * c + j];
    }
    U(i, i) = fixed.sign[i] * std::exp(in[2][i]);
  }
  const Eigen::MatrixXd w = Dense(LuWeight(in[0], in[1], in[2], fixed));
  const Eigen::MatrixXd w_inv = Dense(LuWeightInverse(in[0], in[1], in[2], fixed));
  EXPECT_LT((w - P * L * U).cwiseAbs().maxCoeff(), 1e-14);
  EXPECT_LT((w_inv * w - Eigen::MatrixXd::Identity(c, c)).cwiseAbs().maxCoeff(), 1e-13);
  EXPECT_LT((w * w_inv - Eigen::MatrixXd::Identity(c, c)).cwiseAbs().maxCoeff(), 1e-13);
  // Entries outside the strictly lower part of l and the strictly upper part of u are unused.
  std::vector<Tensor<double>> masked{in[0].Clone(), in[1].Clone(), in[2]};
  for (int64_t i = 0; i < c; ++i)
    for (int64_t j = i; j < c; ++j) masked[0][i * c + j] = 9, masked[1][j * c + i] = -9;
  EXPECT_EQ((Dense(LuWeight(masked[0], masked[1], masked[2], fixed)) - w).cwiseAbs().maxCoeff(), 0);
}

TEST(LuWeight, SameResultForAnyThreadCount) {
  const int64_t c = 200;  // big enough for ParallelGemm to split the products
  // OpenBLAS as the float GEMM ($FLOWCLAS_SGEMM=openblas, the sanitizer trees) rounds products
  // over blocks of C of another width differently in the last bits (tests/graph/thread_count.h,
  // docs/design-notes.md), and so, measured here, do Eigen's for these C x C products: the bits
  // are promised, and checked, with oneDNN's, the default float GEMM.
  if (std::string(GemmBackendName(ActiveGemmBackend())) != "onednn")
    GTEST_SKIP() << "float GEMM is " << GemmBackendName(ActiveGemmBackend())
                 << ", whose products over C blocks of other widths round differently";
  const LuFixedFactors f = Fixed(c);
  const std::vector<Tensor<double>> in = Factors(c, 5);
  for (bool inverse : {false, true})
    testing::ExpectSameForAnyThreadCount([&] {
      return testing::ValueAndGrads(in, [&](const std::vector<Var<float>>& v) {
        return inverse ? LuWeightInverse(v[0], v[1], v[2], f) : LuWeight(v[0], v[1], v[2], f);
      });
    });
}

TEST(LuWeight, ErrorsNameTheOpAndWhatIsWrong) {
  const Tensor<float> m(Shape{3, 3}), s(Shape{3});
  LuFixedFactors f{{0, 2, 1}, {1, -1, 1}};
  auto message = [&](const Tensor<float>& l, const Tensor<float>& u, const Tensor<float>& log_s,
                     const LuFixedFactors& fixed) {
    return testing::ErrorOf<std::invalid_argument>([&] { LuWeight(l, u, log_s, fixed); });
  };
  EXPECT_EQ(message(m, m, s, f), "(no error)");
  std::string e = message(Tensor<float>(Shape{3, 4}), m, s, f);
  EXPECT_NE(e.find("LuWeight: l must be C x C"), std::string::npos) << e;
  e = message(m, Tensor<float>(Shape{4, 4}), s, f);
  EXPECT_NE(e.find("u must be C x C like l"), std::string::npos) << e;
  e = message(m, m, Tensor<float>(Shape{1, 3, 1, 1}), f);
  EXPECT_NE(e.find("log_s must be [C]"), std::string::npos) << e;
  e = message(m, m, s, {{0, 2, 2}, f.sign});
  EXPECT_NE(e.find("LuWeight: perm is not a permutation of 3 channels"), std::string::npos) << e;
  e = message(m, m, s, {{0, 1}, f.sign});
  EXPECT_NE(e.find("perm is not a permutation of 3 channels"), std::string::npos) << e;
  e = message(m, m, s, {f.perm, {1, 0, 1}});
  EXPECT_NE(e.find("sign is not 3 entries of +1 or -1"), std::string::npos) << e;
  e = testing::ErrorOf<std::invalid_argument>([&] {
    LuWeightInverse(m, m, s, {{0, 3, 1}, f.sign});
  });
  EXPECT_NE(e.find("LuWeightInverse: perm is not a permutation"), std::string::npos) << e;
}

}  // namespace
}  // namespace flowclas
