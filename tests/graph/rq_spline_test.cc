// The rational-quadratic spline (graph/ops/rq_spline.h): its gradient against jets and finite
// differences, forward and inverse, inside and outside the tails and at the bins' edges; the
// round trip; the log-det against the jet derivative; the knots, the end slopes and the tails;
// float against double, thread counts, and the errors. Its values against nflows are in
// tests/layers/spline_coupling_test.cc (tests/reference/fixtures/spline.json).

#include "graph/ops/rq_spline.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "graph/ops/channels.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "tests/error_of.h"
#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::GradCheck;
using testing::RandomNormal;
using testing::RandomUniform;

constexpr int64_t kBins = 4;
constexpr int64_t kPer = 3 * kBins - 1;
const RQSplineOptions kOptions{.bins = kBins, .bound = 2.5, .temperature = 1.5};

// y and logdet side by side along the channels, so that one cotangent checks both.
template <typename X>
X Joint(const X& x, const X& params, bool inverse, const RQSplineOptions& o = kOptions) {
  auto [y, logdet] = RationalQuadraticSpline(x, params, o, inverse);
  return ConcatChannels({y, logdet});
}

// Uniform in [-1.3 B, 1.3 B] (about a quarter in the tails), kept 0.01 away from +-B, where the
// map has a kink in its second derivative (finite differences of the log-det would straddle it).
Tensor<double> MixedInputs(const Shape& shape, uint64_t seed, double bound) {
  Tensor<double> x = RandomUniform(shape, seed, -1.3 * bound, 1.3 * bound);
  for (int64_t i = 0; i < x.numel(); ++i)
    if (std::abs(std::abs(x[i]) - bound) < 0.01) x[i] += x[i] > 0 ? 0.02 : -0.02;
  return x;
}

// The knots x_0..x_K of one element's widths logits u_0..u_{K-1} (test-side, from the header's
// formula).
std::vector<double> Knots(const std::vector<double>& u, double tau, double bound, double min) {
  const int64_t K = u.size();
  double m = u[0] / tau, sum = 0;
  for (double v : u) m = std::max(m, v / tau);
  for (double v : u) sum += std::exp(v / tau - m);
  std::vector<double> knots{-bound};
  double acc = 0;
  for (int64_t j = 0; j + 1 < K; ++j) {
    acc += min + (1 - min * K) * std::exp(u[j] / tau - m) / sum;
    knots.push_back(2 * bound * acc - bound);
  }
  knots.push_back(bound);
  return knots;
}

// Element i's width (h = 0) or height (h = 1) logits of a 1 x 1 x 1 x n input's params.
std::vector<double> Logits(const Tensor<double>& params, int64_t n, int64_t i, int h) {
  std::vector<double> u;
  for (int64_t j = 0; j < kBins; ++j) u.push_back(params[(h * kBins + j) * n + i]);
  return u;
}

TEST(RationalQuadraticSpline, PassesGradcheckInsideAndOutsideTheTails) {
  const Tensor<double> x = MixedInputs(Shape{2, 3, 2, 3}, 1, kOptions.bound);
  const Tensor<double> params = RandomNormal(Shape{2, 3 * kPer, 2, 3}, 2, 0, 1.5);
  int64_t outside = 0;
  for (int64_t i = 0; i < x.numel(); ++i) outside += std::abs(x[i]) > kOptions.bound;
  ASSERT_GE(outside, 4);
  ASSERT_LE(outside, 32);
  for (bool inverse : {false, true}) {
    auto f = [inverse](const auto& v) { return Joint(v[0], v[1], inverse); };
    EXPECT_TRUE(GradCheck(f, {x, params})) << (inverse ? "inverse" : "forward");
  }
}

TEST(RationalQuadraticSpline, PassesGradcheckAtTheBinEdges) {
  // Each element 1e-9 on either side of one of its inner knots (or on it): the bin choice flips
  // there, the value and the slope do not. Finite differences would straddle the edge, where the
  // log-det's derivative jumps, so this is the adjoint and full-Jacobian check.
  const int64_t n = 6;
  const Tensor<double> params = RandomNormal(Shape{1, kPer, 1, n}, 3);
  for (bool inverse : {false, true}) {
    Tensor<double> x(Shape{1, 1, 1, n});
    for (int64_t i = 0; i < n; ++i) {
      const std::vector<double> knots =
          Knots(Logits(params, n, i, inverse ? 1 : 0), kOptions.temperature, kOptions.bound,
                inverse ? kOptions.min_bin_height : kOptions.min_bin_width);
      x[i] = knots[1 + i % (kBins - 1)] + (i % 3 - 1) * 1e-9;
    }
    testing::GradCheckOptions o;
    o.fd_max_entries = 0;
    auto f = [inverse](const auto& v) { return Joint(v[0], v[1], inverse); };
    EXPECT_TRUE(GradCheck(f, {x, params}, o)) << (inverse ? "inverse" : "forward");
  }
}

TEST(RationalQuadraticSpline, MapsKnotsToKnotsAndInverseUndoesForward) {
  const int64_t n = 40;
  const Tensor<double> params = RandomNormal(Shape{1, kPer, 1, n}, 4, 0, 2);
  Tensor<double> x = MixedInputs(Shape{1, 1, 1, n}, 5, kOptions.bound);
  std::vector<double> y_knot(n, NAN);
  for (int64_t i = 0; i < 10; ++i) {  // the first 10 exactly on a knot, ends included
    const int64_t j = i % (kBins + 1);
    x[i] = Knots(Logits(params, n, i, 0), kOptions.temperature, kOptions.bound,
                 kOptions.min_bin_width)[j];
    y_knot[i] = Knots(Logits(params, n, i, 1), kOptions.temperature, kOptions.bound,
                      kOptions.min_bin_height)[j];
  }
  const auto [y, logdet] = RationalQuadraticSpline(x, params, kOptions, false);
  const auto [x_back, logdet_back] = RationalQuadraticSpline(y, params, kOptions, true);
  for (int64_t i = 0; i < n; ++i) {
    if (i < 10) {
      EXPECT_NEAR(y[i], y_knot[i], 1e-14) << i;
    }
    EXPECT_NEAR(x_back[i], x[i], 1e-12) << i;
    EXPECT_NEAR(logdet[i] + logdet_back[i], 0.0, 1e-11) << i;
  }
}

TEST(RationalQuadraticSpline, LogdetIsTheLogOfTheSlopeSummedOverChannels) {
  const Tensor<double> x = MixedInputs(Shape{2, 3, 2, 2}, 6, kOptions.bound);
  const Tensor<double> params = RandomNormal(Shape{2, 3 * kPer, 2, 2}, 7);
  for (bool inverse : {false, true}) {
    Tensor<JetD1> xj(x.shape()), pj(params.shape());
    for (int64_t i = 0; i < x.numel(); ++i) xj[i] = JetD1(x[i], 0);
    for (int64_t i = 0; i < params.numel(); ++i) pj[i] = JetD1(params[i]);
    const auto [y, logdet] = RationalQuadraticSpline(xj, pj, kOptions, inverse);
    for (int64_t b = 0; b < 2; ++b)
      for (int64_t p = 0; p < 4; ++p) {
        double sum = 0;
        for (int64_t c = 0; c < 3; ++c) sum += std::log(y[(b * 3 + c) * 4 + p].v[0]);
        EXPECT_NEAR(logdet[b * 4 + p].a, sum, 1e-12) << b << ", " << p;
      }
  }
}

TEST(RationalQuadraticSpline, SlopeIsOneAtTheBoundsAndTheTailsAreTheIdentity) {
  // At +-B the spline's end derivatives, min_d + softplus(log(e^(1 - min_d) - 1)), are 1, so
  // the log-det is 0 there and y = +-B; beyond, y = x, log-det 0 and no parameter gradient.
  const double B = kOptions.bound;
  const std::vector<double> xs{-B, B, -B - 1e-9, B + 1e-9, -7, 40};
  const int64_t n = xs.size();
  const Tensor<double> params = RandomNormal(Shape{1, kPer, 1, n}, 8, 0, 2);
  for (bool inverse : {false, true}) {
    Var<double> x(Tensor<double>(Shape{1, 1, 1, n}, xs), true);
    Var<double> p(params.Clone(), true);
    const auto [y, logdet] = RationalQuadraticSpline(x, p, kOptions, inverse);
    for (int64_t i = 0; i < n; ++i) {
      if (i < 2) {
        EXPECT_NEAR(y.value()[i], xs[i], 1e-14) << i;
      } else {
        EXPECT_EQ(y.value()[i], xs[i]) << i;
      }
      EXPECT_NEAR(logdet.value()[i], 0.0, 1e-14) << i;
    }
    const Tensor<double> g = RandomNormal(Shape{1, 1, 1, n}, 9);
    Backward(y, g);
    for (int64_t i = 2; i < n; ++i) {
      EXPECT_EQ(x.grad()[i], g[i]) << i;
      for (int64_t j = 0; j < kPer; ++j) EXPECT_EQ(p.grad()[j * n + i], 0.0) << i << ", " << j;
    }
  }
}

TEST(RationalQuadraticSpline, OneBinIsTheIdentity) {
  const RQSplineOptions one{.bins = 1, .bound = 2};
  const Tensor<double> x = MixedInputs(Shape{1, 2, 3, 3}, 10, 2);
  const auto [y, logdet] =
      RationalQuadraticSpline(x, RandomNormal(Shape{1, 4, 3, 3}, 11), one, false);
  for (int64_t i = 0; i < x.numel(); ++i) EXPECT_NEAR(y[i], x[i], 1e-14) << i;
  for (int64_t i = 0; i < logdet.numel(); ++i) EXPECT_NEAR(logdet[i], 0.0, 1e-14) << i;
}

TEST(RationalQuadraticSpline, FloatMatchesDouble) {
  const Tensor<double> x = MixedInputs(Shape{2, 5, 7, 9}, 12, kOptions.bound);
  const Tensor<double> params = RandomNormal(Shape{2, 5 * kPer, 7, 9}, 13, 0, 1.5);
  for (bool inverse : {false, true}) {
    auto f = [inverse](const auto& v) { return Joint(v[0], v[1], inverse); };
    EXPECT_TRUE(testing::FloatMatchesDouble(f, {x, params}, 2e-5)) << inverse;
  }
}

TEST(RationalQuadraticSpline, FloatInverseStaysFiniteForExtremeBins) {
  // Logits of standard deviation 8 make bins of the least size beside bins of nearly all of
  // [-B, B]; float rounding then puts some roots of the quadratic outside [0, 1], which the
  // inverse clamps into the bin (nflows' formula would give NaN log-dets).
  const RQSplineOptions o{.bins = 8, .bound = 3};
  const int64_t n = 1 << 16;
  const Tensor<float> y = Cast<float>(RandomUniform(Shape{1, 1, 1, n}, 16, -3, 3));
  const Tensor<float> u = Cast<float>(RandomNormal(Shape{1, 23, 1, n}, 17, 0, 8));
  Var<float> vy(y, true), vu(u, true);
  const auto [x, logdet] = RationalQuadraticSpline(vy, vu, o, /*inverse=*/true);
  Backward(Add(Sum(x), Sum(logdet)));
  for (const Tensor<float>* t : {&x.value(), &logdet.value(), &vy.grad(), &vu.grad()})
    for (int64_t i = 0; i < t->numel(); ++i) ASSERT_TRUE(std::isfinite((*t)[i])) << i;
}

TEST(RationalQuadraticSpline, SameResultForAnyThreadCount) {
  const Shape big = testing::LargeShape();
  const std::vector<Tensor<double>> args{
      MixedInputs(big, 14, kOptions.bound),
      RandomNormal(Shape{big[0], big[1] * kPer, big[2], big[3]}, 15)};
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r;
    for (bool inverse : {false, true})
      for (const Tensor<float>& t :
           testing::ValueAndGrads(args, [inverse](const std::vector<Var<float>>& in) {
             return Joint(in[0], in[1], inverse);
           }))
        r.push_back(t);
    return r;
  });
}

TEST(RationalQuadraticSpline, ErrorsNameTheOpTheOptionAndTheShapes) {
  auto message = [](const Shape& x, const Shape& p, const RQSplineOptions& o) {
    return testing::ErrorOf<std::invalid_argument>(
        [&] { RationalQuadraticSpline(Tensor<float>(x), Tensor<float>(p), o, false); });
  };
  std::string m = message(Shape{2, 3, 4, 4}, Shape{2, 3 * 22, 4, 4}, RQSplineOptions{});
  EXPECT_NE(m.find("RationalQuadraticSpline: params must be B x C*(3K-1) x H x W, 3K-1 = 23"),
            std::string::npos)
      << m;
  EXPECT_NE(m.find("[2, 66, 4, 4]"), std::string::npos) << m;
  m = message(Shape{6, 4}, Shape{6, 4}, RQSplineOptions{});
  EXPECT_NE(m.find("x must be B x C x H x W"), std::string::npos) << m;
  m = message(Shape{1, 1, 1, 1}, Shape{1, 2, 1, 1}, RQSplineOptions{.bins = 0});
  EXPECT_NE(m.find("RationalQuadraticSpline: option bins: must be from 1 to 4096, got 0"),
            std::string::npos)
      << m;
  m = message(Shape{1, 1, 1, 1}, Shape{1, 11, 1, 1},
              RQSplineOptions{.bins = 4, .min_bin_height = 0.3});
  EXPECT_NE(m.find("option min_bin_height: min_bin_height * bins must be <= 1, got 0.3 * 4"),
            std::string::npos)
      << m;
  EXPECT_NE(RQSplineOptionsError({.min_derivative = 1}).find("option min_derivative"),
            std::string::npos);
  EXPECT_NE(RQSplineOptionsError({.bound = 0}).find("option bound: must be > 0"),
            std::string::npos);
  EXPECT_EQ(RQSplineOptionsError({.bins = 1000, .min_bin_width = 1e-3, .min_bin_height = 1e-3}),
            "");
}

}  // namespace
}  // namespace flowclas
