// Conv2d: gradchecks (k = 1, 3, 5, with and without bias), float vs double, a hand-written direct
// convolution, the OpenBLAS fast path against the Eigen reference, determinism, shape errors.
#include "graph/ops/conv2d.h"

#include <gtest/gtest.h>

#include <vector>

#include <cmath>
#include <iterator>
#include <stdexcept>
#include <string>

#include "graph/ops/gemm.h"
#include "graph/parallel.h"
#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;

// y[b, o, h, w] = bias[o] + sum_{c,i,j} w[o, c, i, j] x[b, c, h + i - p, w + j - p], as loops.
Tensor<double> NaiveConv(const Tensor<double>& x, const Tensor<double>& w,
                         const Tensor<double>& bias) {
  const int64_t B = x.dim(0), C = x.dim(1), H = x.dim(2), W = x.dim(3), O = w.dim(0);
  const int64_t k = w.dim(2), p = k / 2;
  Tensor<double> y(Shape{B, O, H, W});
  for (int64_t b = 0; b < B; ++b)
    for (int64_t o = 0; o < O; ++o)
      for (int64_t h = 0; h < H; ++h)
        for (int64_t v = 0; v < W; ++v) {
          double s = bias.defined() ? bias[o] : 0.0;
          for (int64_t c = 0; c < C; ++c)
            for (int64_t i = 0; i < k; ++i)
              for (int64_t j = 0; j < k; ++j) {
                const int64_t hs = h + i - p, vs = v + j - p;
                if (hs >= 0 && hs < H && vs >= 0 && vs < W)
                  s += w.at(o, c, i, j) * x.at(b, c, hs, vs);
              }
          y.at(b, o, h, v) = s;
        }
  return y;
}

double MaxAbsDiff(const Tensor<double>& a, const Tensor<double>& b) {
  double d = 0;
  for (int64_t i = 0; i < a.numel(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}
double MaxAbs(const Tensor<double>& a) {
  double d = 0;
  for (int64_t i = 0; i < a.numel(); ++i) d = std::max(d, std::abs(a[i]));
  return d;
}

class Conv2dKernel : public ::testing::TestWithParam<int> {};

TEST_P(Conv2dKernel, PassesGradcheckWithBias) {
  const int k = GetParam();
  const Tensor<double> x = RandomNormal(Shape{2, 3, 5, 6}, 1),
                       w = RandomNormal(Shape{4, 3, k, k}, 2), bias = RandomNormal(Shape{4}, 3);
  EXPECT_TRUE(GradCheck([](const auto& in) { return Conv2d(in[0], in[1], in[2]); }, {x, w, bias}));
}

TEST_P(Conv2dKernel, PassesGradcheckWithoutBias) {
  const int k = GetParam();
  const Tensor<double> x = RandomNormal(Shape{2, 3, 5, 6}, 4),
                       w = RandomNormal(Shape{4, 3, k, k}, 5);
  EXPECT_TRUE(GradCheck([](const auto& in) { return Conv2d(in[0], in[1]); }, {x, w}));
}

TEST_P(Conv2dKernel, FloatMatchesDouble) {
  const int k = GetParam();
  const Tensor<double> x = RandomNormal(Shape{2, 5, 6, 7}, 6),
                       w = RandomNormal(Shape{3, 5, k, k}, 7), bias = RandomNormal(Shape{3}, 8);
  EXPECT_TRUE(
      FloatMatchesDouble([](const auto& in) { return Conv2d(in[0], in[1], in[2]); }, {x, w, bias}));
}

TEST_P(Conv2dKernel, MatchesDirectConvolutionOnBothBackends) {
  const int k = GetParam();
  const Tensor<double> x = RandomNormal(Shape{3, 5, 9, 11}, 9),
                       w = RandomNormal(Shape{7, 5, k, k}, 10), bias = RandomNormal(Shape{7}, 11);
  const Tensor<double> expected = NaiveConv(x, w, bias);
  std::vector<GemmBackend> backends{GemmBackend::kEigen};
  if (BlasAvailable()) backends.push_back(GemmBackend::kBlas);
  for (GemmBackend backend : backends) {
    ScopedGemmBackend scoped(backend);
    EXPECT_LT(MaxAbsDiff(Conv2d(x, w, bias), expected), 1e-12 * (1 + MaxAbs(expected)))
        << GemmBackendName(backend);
    const Tensor<double> yf =
        Cast<double>(Conv2d(Cast<float>(x), Cast<float>(w), Cast<float>(bias)));
    EXPECT_LT(MaxAbsDiff(yf, expected), 1e-5 * (1 + MaxAbs(expected))) << GemmBackendName(backend);
  }
}

INSTANTIATE_TEST_SUITE_P(KernelSizes, Conv2dKernel, ::testing::Values(1, 3, 5));

TEST(Conv2d, FullJacobianOnATinyInput) {
  // Small enough (60 inputs, 24 outputs) for GradCheck's full-Jacobian comparison to run.
  const Tensor<double> x = RandomNormal(Shape{1, 2, 3, 4}, 12),
                       w = RandomNormal(Shape{2, 2, 3, 3}, 13);
  EXPECT_TRUE(GradCheck([](const auto& in) { return Conv2d(in[0], in[1]); }, {x, w}));
}

TEST(Conv2d, GradcheckOnlyTheInput) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 4, 5}, 14),
                       w = RandomNormal(Shape{2, 3, 3, 3}, 15);
  testing::GradCheckOptions options;
  options.differentiable = {true, false};
  EXPECT_TRUE(GradCheck([](const auto& in) { return Conv2d(in[0], in[1]); }, {x, w}, options));
}

// The OpenBLAS path (float) against the Eigen reference, forward and all three gradients, on
// shapes where images are split into row bands (odd batch) and GEMM blocks are not multiples of
// any kernel width.
TEST(Conv2d, BlasFastPathMatchesEigenReference) {
  if (!BlasAvailable()) GTEST_SKIP() << "built without OpenBLAS";
  for (int k : {1, 3}) {
    const Tensor<float> x = Cast<float>(RandomNormal(Shape{3, 19, 13, 17}, 16));
    const Tensor<float> w = Cast<float>(RandomNormal(Shape{23, 19, k, k}, 17, 0, 0.2));
    const Tensor<float> bias = Cast<float>(RandomNormal(Shape{23}, 18));
    const Tensor<float> g = Cast<float>(RandomNormal(Shape{3, 23, 13, 17}, 19));
    auto run = [&](GemmBackend backend) {
      ScopedGemmBackend scoped(backend);
      return std::vector<Tensor<double>>{
          Cast<double>(Conv2d(x, w, bias)), Cast<double>(Conv2dInputGrad(g, w)),
          Cast<double>(Conv2dWeightGrad(x, g, k)), Cast<double>(Conv2dBiasGrad(g))};
    };
    const std::vector<Tensor<double>> fast = run(GemmBackend::kBlas),
                                      ref = run(GemmBackend::kEigen);
    for (size_t i = 0; i < fast.size(); ++i)
      EXPECT_LT(MaxAbsDiff(fast[i], ref[i]), 2e-6 * MaxAbs(ref[i])) << "k " << k << " result " << i;
  }
}

TEST(Conv2d, RepeatedRunsAreBitIdenticalAndThreadCountOnlyRounds) {
  const Tensor<float> x = Cast<float>(RandomNormal(Shape{3, 8, 10, 12}, 20));
  const Tensor<float> w = Cast<float>(RandomNormal(Shape{6, 8, 3, 3}, 21));
  const Tensor<float> g = Cast<float>(RandomNormal(Shape{3, 6, 10, 12}, 22));
  const int saved = NumThreads();
  SetNumThreads(2);  // B = 3 on two threads: six half-image tasks
  const Tensor<float> gw1 = Conv2dWeightGrad(x, g, 3), gw2 = Conv2dWeightGrad(x, g, 3);
  const Tensor<float> y1 = Conv2d(x, w), y2 = Conv2d(x, w);
  // Bit equality: one computation (same backend, same thread count, same task split) on one
  // input, run twice into two allocations. Every tensor and scratch buffer is 64-byte aligned
  // (graph/aligned_buffer.h), so no kernel's path depends on where the heap put them.
  for (int64_t i = 0; i < gw1.numel(); ++i) ASSERT_EQ(gw1[i], gw2[i]) << i;
  for (int64_t i = 0; i < y1.numel(); ++i) ASSERT_EQ(y1[i], y2[i]) << i;
  SetNumThreads(1);
  const Tensor<double> gw_serial = Cast<double>(Conv2dWeightGrad(x, g, 3));
  SetNumThreads(saved);
  EXPECT_LT(MaxAbsDiff(Cast<double>(gw1), gw_serial), 1e-5 * MaxAbs(gw_serial));
}

TEST(Conv2d, InputGradIsTheAdjointOfTheForward) {
  // <g, conv(x, w)> = <conv_input_grad(g, w), x> on a shape large enough for the threaded path.
  const Tensor<double> x = RandomNormal(Shape{2, 6, 7, 9}, 23),
                       w = RandomNormal(Shape{5, 6, 3, 3}, 24);
  const Tensor<double> g = RandomNormal(Shape{2, 5, 7, 9}, 25);
  const Tensor<double> y = Conv2d(x, w), g_x = Conv2dInputGrad(g, w);
  double lhs = 0, rhs = 0;
  for (int64_t i = 0; i < y.numel(); ++i) lhs += g[i] * y[i];
  for (int64_t i = 0; i < x.numel(); ++i) rhs += g_x[i] * x[i];
  EXPECT_NEAR(lhs, rhs, 1e-10 * std::abs(lhs));
}

TEST(Conv2d, ShapeErrorsNameOpAndBothShapes) {
  Var<float> x(Tensor<float>(Shape{2, 3, 4, 4}));
  auto expect_error = [](auto&& f, const std::string& a, const std::string& b) {
    try {
      f();
      FAIL() << "expected a shape error";
    } catch (const std::invalid_argument& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find("Conv2d"), std::string::npos) << msg;
      EXPECT_NE(msg.find(a), std::string::npos) << msg;
      EXPECT_NE(msg.find(b), std::string::npos) << msg;
    }
  };
  expect_error(
      [&] {
        Conv2d(x, Var<float>(Tensor<float>(Shape{5, 4, 3, 3})));
      },
      "[2, 3, 4, 4]", "[5, 4, 3, 3]");
  expect_error(
      [&] {
        Conv2d(x, Var<float>(Tensor<float>(Shape{5, 3, 2, 2})));
      },
      "[2, 3, 4, 4]", "[5, 3, 2, 2]");
  expect_error(
      [&] {
        Conv2d(x, Var<float>(Tensor<float>(Shape{5, 3, 1, 1})),
               Var<float>(Tensor<float>(Shape{4})));
      },
      "[5, 3, 1, 1]", "[4]");
}

TEST(Conv2d, BiasGradIsTheSameForAnyThreadCount) {
  const Tensor<float> g = Cast<float>(RandomNormal(testing::LargeShape(), 26));
  testing::ExpectSameForAnyThreadCount(
      [&] { return std::vector<Tensor<float>>{Conv2dBiasGrad(g)}; });
}

// ---- oneDNN's convolution primitives (graph/ops/conv2d_onednn.h) ----

bool OneDnnLoaded() {
  return BlasAvailable() && std::string(GemmBackendName(GemmBackend::kBlas)) == "onednn";
}

struct PrimitiveCase {
  int64_t batch, c_in, c_out, k, height, width;
};
// Whole images (B >= 2) and two halves of the output channels (B = 1, H not a multiple of the
// Winograd tile), channel counts that are and are not multiples of the 16-lane blocks, one image
// too narrow to split (16 channels), and a 5x5 kernel (direct only).
constexpr PrimitiveCase kPrimitiveCases[] = {
    {4, 32, 48, 3, 16, 24}, {1, 32, 32, 3, 37, 20}, {3, 19, 23, 3, 13, 17}, {1, 16, 16, 5, 24, 12}};

// y, g_x, g_w of one case in float on the active path, as doubles.
std::vector<Tensor<double>> FloatConvResults(const PrimitiveCase& c) {
  const Tensor<float> x = Cast<float>(RandomNormal(Shape{c.batch, c.c_in, c.height, c.width}, 30));
  const Tensor<float> w = Cast<float>(RandomNormal(Shape{c.c_out, c.c_in, c.k, c.k}, 31, 0, 0.2));
  const Tensor<float> bias = Cast<float>(RandomNormal(Shape{c.c_out}, 32));
  const Tensor<float> g = Cast<float>(RandomNormal(Shape{c.batch, c.c_out, c.height, c.width}, 33));
  return {Cast<double>(Conv2d(x, w, bias)), Cast<double>(Conv2dInputGrad(g, w)),
          Cast<double>(Conv2dWeightGrad(x, g, static_cast<int>(c.k)))};
}

std::vector<Tensor<double>> DoubleConvResults(const PrimitiveCase& c) {
  ScopedGemmBackend eigen(GemmBackend::kEigen);
  const Tensor<double> x =
      Cast<double>(Cast<float>(RandomNormal(Shape{c.batch, c.c_in, c.height, c.width}, 30)));
  const Tensor<double> w =
      Cast<double>(Cast<float>(RandomNormal(Shape{c.c_out, c.c_in, c.k, c.k}, 31, 0, 0.2)));
  const Tensor<double> bias = Cast<double>(Cast<float>(RandomNormal(Shape{c.c_out}, 32)));
  const Tensor<double> g =
      Cast<double>(Cast<float>(RandomNormal(Shape{c.batch, c.c_out, c.height, c.width}, 33)));
  return {Conv2d(x, w, bias), Conv2dInputGrad(g, w), Conv2dWeightGrad(x, g, static_cast<int>(c.k))};
}

// The stated tolerances, relative to the largest entry of each result: the direct kernel rounds
// like any float dot product (2e-6 here); Winograd's transforms add their own rounding, bounded
// at 1e-4 (the bound against the f32 direct result we build to; these measure 1.1e-6 to 1.6e-6,
// the direct kernel 3.6e-7 to 5.0e-7).
TEST(Conv2d, OneDnnPrimitivesMatchTheDoubleReferenceWithinTheirTolerances) {
  if (!OneDnnLoaded())
    GTEST_SKIP() << "oneDNN is not loaded (float GEMM: " << GemmBackendName(ActiveGemmBackend())
                 << ")";
  ScopedGemmBackend blas(GemmBackend::kBlas);
  const char* names[] = {"y", "g_x", "g_w"};
  for (const PrimitiveCase& c : kPrimitiveCases) {
    const std::vector<Tensor<double>> ref = DoubleConvResults(c);
    std::vector<Tensor<double>> direct;
    for (ConvAlgorithm algorithm : {ConvAlgorithm::kDirect, ConvAlgorithm::kWinograd}) {
      ScopedConvAlgorithm scoped(algorithm);
      const std::vector<Tensor<double>> got = FloatConvResults(c);
      const double tolerance = algorithm == ConvAlgorithm::kDirect ? 2e-6 : 1e-4;
      for (size_t i = 0; i < got.size(); ++i) {
        const std::string where = std::string(NameOf(algorithm)) + " " + names[i] + " B " +
                                  std::to_string(c.batch) + " Cin " + std::to_string(c.c_in) +
                                  " k " + std::to_string(c.k) + " " +
                                  ConvImplementation(c.c_in, c.c_out, c.k, c.height, c.width);
        EXPECT_LT(MaxAbsDiff(got[i], ref[i]), tolerance * MaxAbs(ref[i])) << where;
        if (algorithm == ConvAlgorithm::kWinograd) {
          EXPECT_LT(MaxAbsDiff(got[i], direct[i]), 1e-4 * MaxAbs(direct[i])) << where;
        }
      }
      if (algorithm == ConvAlgorithm::kDirect) direct = got;
    }
  }
}

// Where the CPU has AVX-512, a 3x3 convolution really runs Winograd (a fallback to the direct
// kernel would pass the tolerance test above unnoticed), and kGemm really is im2col + GEMM.
TEST(Conv2d, TheChosenAlgorithmIsTheOneThatRuns) {
  if (!OneDnnLoaded()) GTEST_SKIP() << "oneDNN is not loaded";
  ScopedGemmBackend blas(GemmBackend::kBlas);
  {
    ScopedConvAlgorithm winograd(ConvAlgorithm::kWinograd);
    const std::string name = ConvImplementation(32, 32, 3, 16, 24);
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f")) {
      EXPECT_NE(name.find("wino"), std::string::npos) << name;
    }
    EXPECT_EQ(ConvImplementation(32, 32, 5, 16, 24).find("wino"), std::string::npos);
  }
  {
    ScopedConvAlgorithm direct(ConvAlgorithm::kDirect);
    const std::string name = ConvImplementation(32, 32, 3, 16, 24);
    EXPECT_EQ(name.rfind("onednn ", 0), 0u) << name;
    EXPECT_EQ(name.find("wino"), std::string::npos) << name;
  }
  ScopedConvAlgorithm gemm(ConvAlgorithm::kGemm);
  EXPECT_EQ(ConvImplementation(32, 32, 3, 16, 24), "im2col + gemm (onednn)");
}

// The tasks are cut from the shape alone and each is one single-threaded primitive call, so the
// bits do not depend on the thread count: whole images (B = 3) and channel halves (B = 1).
TEST(Conv2d, OneDnnPrimitivesGiveTheSameBitsForAnyThreadCount) {
  if (!OneDnnLoaded()) GTEST_SKIP() << "oneDNN is not loaded";
  ScopedGemmBackend blas(GemmBackend::kBlas);
  for (ConvAlgorithm algorithm : {ConvAlgorithm::kWinograd, ConvAlgorithm::kDirect}) {
    ScopedConvAlgorithm scoped(algorithm);
    for (int64_t batch : {1, 3}) {
      const Tensor<double> x = RandomNormal(Shape{batch, 32, 24, 20}, 34);
      const Tensor<double> w = RandomNormal(Shape{32, 32, 3, 3}, 35, 0, 0.2);
      testing::ExpectSameForAnyThreadCount([&] {
        return testing::ValueAndGrads(
            {x, w}, [](const std::vector<Var<float>>& in) { return Conv2d(in[0], in[1]); });
      });
    }
  }
}

// bf16 convolutions (ConvPrecision::kBf16) round each product's inputs to 8 bits of mantissa:
// within 1e-2 of the largest entry of each result (2.0e-3 to 3.0e-3 measured), the same bits for
// any thread count, and the kernel that runs is oneDNN's bf16 one, for 1 x 1 kernels too.
TEST(Conv2d, Bf16ConvolutionsMatchTheDoubleReferenceWithinTheirTolerance) {
  if (!Bf16ConvolutionsSupported()) {
    EXPECT_THROW(SetConvPrecision(ConvPrecision::kBf16), std::invalid_argument);
    GTEST_SKIP() << "no bf16 convolutions here (oneDNN and AVX512-BF16 needed)";
  }
  ScopedGemmBackend blas(GemmBackend::kBlas);
  SetConvPrecision(ConvPrecision::kBf16);
  const char* names[] = {"y", "g_x", "g_w"};
  constexpr PrimitiveCase kPointwise[] = {{4, 32, 48, 1, 16, 24}, {1, 64, 40, 1, 13, 17}};
  std::vector<PrimitiveCase> cases(std::begin(kPrimitiveCases), std::end(kPrimitiveCases));
  cases.insert(cases.end(), std::begin(kPointwise), std::end(kPointwise));
  for (const PrimitiveCase& c : cases) {
    EXPECT_NE(
        ConvImplementation(c.c_in, c.c_out, static_cast<int>(c.k), c.height, c.width).find("bf16"),
        std::string::npos);
    const std::vector<Tensor<double>> ref = DoubleConvResults(c), got = FloatConvResults(c);
    for (size_t i = 0; i < got.size(); ++i)
      EXPECT_LT(MaxAbsDiff(got[i], ref[i]), 1e-2 * MaxAbs(ref[i]))
          << names[i] << " B " << c.batch << " Cin " << c.c_in << " k " << c.k;
  }
  const Tensor<double> x = RandomNormal(Shape{1, 32, 24, 20}, 36);
  for (int64_t k : {3, 1}) {
    const Tensor<double> w = RandomNormal(Shape{64, 32, k, k}, 37, 0, 0.2);
    testing::ExpectSameForAnyThreadCount([&] {
      return testing::ValueAndGrads(
          {x, w}, [](const std::vector<Var<float>>& in) { return Conv2d(in[0], in[1]); });
    });
  }
  SetConvPrecision(ConvPrecision::kF32);
}

}  // namespace
}  // namespace flowclas
