// The rational-quadratic spline and the spline coupling against nflows' algorithm in PyTorch
// (tests/reference/make_spline_fixtures.py -> fixtures/spline.json): values, log-dets and every
// gradient to 1e-10 in double (the layer also in float); and the layer's registration: its
// canonical options and the options and channel counts it refuses.
#include "layers/spline_coupling.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "graph/ops/channels.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "layers/flow_registry.h"
#include "tests/error_of.h"
#include "tests/json_fixtures.h"

namespace flowclas {
namespace {

using testing::AllClose;
using testing::JsonFixture;
using testing::ShapeOf;
using testing::TensorOf;

// <g_y, y> + <g_ld, logdet>: the loss whose gradients the fixture holds.
template <typename T>
Var<T> Loss(const Var<T>& y, const Var<T>& logdet, const nlohmann::json& g_y,
            const nlohmann::json& g_ld) {
  return Add(Sum(Mul(y, Var<T>(TensorOf<T>(g_y, y.shape())))),
             Sum(Mul(logdet, Var<T>(TensorOf<T>(g_ld, logdet.shape())))));
}

TEST(SplineFixture, SplineMatchesNflowsForwardAndInverse) {
  for (const nlohmann::json& fx : JsonFixture("spline.json")["op"]) {
    const bool inverse = fx["inverse"];
    SCOPED_TRACE(inverse ? "inverse" : "forward");
    const RQSplineOptions o{.bins = fx["bins"], .bound = fx["bound"]};
    const Shape shape = ShapeOf(fx["shape"]);
    const int64_t per = RQSplineParamsPerElement(o.bins);
    const Shape p_shape{shape[0], shape[1] * per, shape[2], shape[3]};
    Var<double> x(TensorOf(fx["x"], shape), true), params(TensorOf(fx["params"], p_shape), true);
    const auto [y, logdet] = RationalQuadraticSpline(x, params, o, inverse);
    EXPECT_TRUE(AllClose(y.value(), fx["y"], 1e-10)) << "y";
    EXPECT_TRUE(AllClose(logdet.value(), fx["logdet"], 1e-10)) << "logdet";
    // Per element: each channel alone (its pixel's log-det is then the element's).
    std::vector<Tensor<double>> per_channel;
    for (int64_t c = 0; c < shape[1]; ++c)
      per_channel.push_back(
          RationalQuadraticSpline(Slice(x.value(), 1, c, c + 1),
                                  Slice(params.value(), 1, c * per, (c + 1) * per), o, inverse)
              .second);
    EXPECT_TRUE(AllClose(Concat(per_channel, 1), fx["logabsdet"], 1e-10)) << "per element";
    Backward(Loss(y, logdet, fx["g_y"], fx["g_logdet"]));
    EXPECT_TRUE(AllClose(x.grad(), fx["grad_x"], 1e-10)) << "grad x";
    EXPECT_TRUE(AllClose(params.grad(), fx["grad_params"], 1e-10)) << "grad params";
  }
}

// The fixture's layer, built as a flow spec builds it (so with the registered temperature,
// sqrt(C1)), with the fixture's weights.
template <typename T>
std::unique_ptr<FlowLayer<T>> FixtureLayer(const nlohmann::json& fx, std::mt19937_64* rng) {
  const FlowLayerType& type = SplineCouplingType();
  auto layer = type.Build<T>(type.canonical({{"bins", std::to_string(fx["bins"].get<int>())},
                                             {"bound", OptionText(fx["bound"].get<double>())},
                                             {"subnet", fx["subnet"]}}),
                             {fx["channels"], 0, 0, rng});
  Archive a;
  for (const auto& [name, p] : fx["params"].items())
    a.PutTensor(name, TensorOf(p["values"], ShapeOf(p["shape"])));
  layer->Load(a);
  return layer;
}

template <typename T>
void CheckLayer(double tol) {
  const nlohmann::json& fx = JsonFixture("spline.json")["layer"];
  std::mt19937_64 rng(0);
  const auto layer = FixtureLayer<T>(fx, &rng);
  const Shape shape = ShapeOf(fx["shape"]);
  const std::vector<std::string> names = layer->ParameterNames();
  ASSERT_EQ(names.size(), fx["params"].size());
  {
    Var<T> x(TensorOf<T>(fx["x"], shape), true);
    const FlowResult<Var<T>> r = layer->Forward(x);
    EXPECT_TRUE(AllClose(r.y.value(), fx["y"], tol)) << "y";
    EXPECT_TRUE(AllClose(r.logdet.value(), fx["logdet"], tol)) << "logdet";
    const FlowResult<Tensor<T>> back = layer->Inverse(r.y.value());
    EXPECT_TRUE(AllClose(back.y, fx["x_back"], tol)) << "inverse of y";
    EXPECT_TRUE(AllClose(back.y, fx["x"], 10 * tol)) << "round trip";
    EXPECT_TRUE(AllClose(back.logdet, fx["logdet_back"], tol)) << "inverse log-det";
    Backward(Loss(r.y, r.logdet, fx["g_y"], fx["g_logdet"]));
    EXPECT_TRUE(AllClose(x.grad(), fx["grad_x"], tol)) << "grad x";
    const std::vector<Var<T>> params = layer->Parameters();
    for (size_t i = 0; i < names.size(); ++i)
      EXPECT_TRUE(AllClose(params[i].grad(), fx["grad_params"][names[i]], tol)) << names[i];
  }
  for (const Var<T>& p : layer->Parameters()) p.ZeroGrad();
  const nlohmann::json& inv = fx["inverse"];
  Var<T> z(TensorOf<T>(inv["z"], shape), true);
  const FlowResult<Var<T>> r = layer->Inverse(z);
  EXPECT_TRUE(AllClose(r.y.value(), inv["x"], tol)) << "inverse x";
  EXPECT_TRUE(AllClose(r.logdet.value(), inv["logdet"], tol)) << "inverse logdet";
  Backward(Loss(r.y, r.logdet, inv["g_x"], inv["g_logdet"]));
  EXPECT_TRUE(AllClose(z.grad(), inv["grad_z"], tol)) << "inverse grad z";
  const std::vector<Var<T>> params = layer->Parameters();
  for (size_t i = 0; i < names.size(); ++i)
    EXPECT_TRUE(AllClose(params[i].grad(), inv["grad_params"][names[i]], tol))
        << "inverse " << names[i];
}

TEST(SplineFixture, CouplingMatchesInDouble) { CheckLayer<double>(1e-10); }
TEST(SplineFixture, CouplingMatchesInFloat) { CheckLayer<float>(1e-4); }

TEST(SplineCouplingType, CanonicalOptionsAndRefusals) {
  const FlowLayerType* type = FindFlowLayerType("spline_coupling");
  ASSERT_NE(type, nullptr);
  EXPECT_EQ(type->names.child_name, "spline");
  const LayerOptionList canonical = type->canonical({{"bound", "2.5"}});
  const LayerOptionList expected{{"bins", "8"},
                                 {"bound", "2.5"},
                                 {"subnet", "residual"},
                                 {"min_bin_width", "0.001"},
                                 {"min_bin_height", "0.001"},
                                 {"min_derivative", "0.001"}};
  EXPECT_EQ(canonical, expected);
  auto refusal = [&](const LayerOptionList& given) {
    return testing::ErrorOf<FlowSpecError>([&] { type->canonical(given); });
  };
  EXPECT_EQ(refusal({{"bins", "0"}}),
            "spline_coupling: option bins: must be from 1 to 4096, got 0");
  EXPECT_EQ(
      refusal({{"bins", "8"}, {"min_bin_width", "0.2"}}),
      "spline_coupling: option min_bin_width: min_bin_width * bins must be <= 1, got 0.2 * 8");
  EXPECT_EQ(refusal({{"min_derivative", "1"}}),
            "spline_coupling: option min_derivative: must be in (0, 1), got 1");
  EXPECT_EQ(refusal({{"bound", "-1"}}),
            "spline_coupling: option bound: must be > 0 and finite, got -1");
  EXPECT_EQ(type->check_channels(canonical, 1), "needs at least 2 channels to split, got 1");
  EXPECT_EQ(type->check_channels(canonical, 2), "");
}

TEST(SplineCouplingType, SubnetGivesThreeKMinusOneValuesPerTransformedChannel) {
  // C = 5: C1 = 3 conditions, C2 = 2 channels of 3K - 1 = 11 values each (K = 4).
  const FlowLayerType& type = SplineCouplingType();
  std::mt19937_64 rng(1);
  for (const char* subnet : {"residual", "simple"}) {
    const auto layer =
        type.Build<double>(type.canonical({{"bins", "4"}, {"subnet", subnet}}), {5, 0, 0, &rng});
    const auto& spline = dynamic_cast<const SplineCoupling<double>&>(*layer);
    EXPECT_EQ(spline.c1(), 3);
    EXPECT_EQ(spline.c2(), 2);
    const Tensor<double> u = spline.subnet()(Tensor<double>(Shape{1, 3, 2, 2}));
    EXPECT_EQ(u.shape(), (Shape{1, 22, 2, 2})) << subnet;
    // nflows' sqrt(hidden): residual hid = C1 = 3; simple 22 (its first conv's output).
    EXPECT_DOUBLE_EQ(spline.spline_options().temperature,
                     std::sqrt(std::string(subnet) == "residual" ? 3.0 : 22.0))
        << subnet;
  }
}

}  // namespace
}  // namespace flowclas
