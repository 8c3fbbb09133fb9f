// AllInOne (layers/all_in_one.h) against FrEIA's AllInOneBlock written out in PyTorch
// (tests/reference/make_all_in_one_fixtures.py): outputs, per-pixel log-det, the inverse and every
// gradient, 1e-10 in double and float tolerance in float; its initialisation; its options in flow
// specs and the fastflow named flow.
#include "layers/all_in_one.h"

#include <gtest/gtest.h>

#include <cmath>

#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "layers/flow.h"
#include "layers/flow_registry.h"
#include "layers/named_flows.h"
#include "tests/error_of.h"
#include "tests/gradcheck.h"
#include "tests/json_fixtures.h"

namespace flowclas {
namespace {

using testing::AllClose;
using testing::ErrorOf;
using testing::JsonFixture;
using testing::ShapeOf;
using testing::TensorOf;

// The fixture case's layer: built with its options, then its parameters and permutation loaded.
template <typename T>
std::unique_ptr<AllInOne<T>> FixtureLayer(const nlohmann::json& fx) {
  std::mt19937_64 rng(0);
  auto layer = std::make_unique<AllInOne<T>>(
      fx["channels"].get<int64_t>(),
      AllInOneOptions{.kernel = fx["kernel"].get<int>(),
                      .hidden_ratio = fx["hidden_ratio"].get<double>(),
                      .clamp = fx["clamp"].get<double>()},
      /*permutation_seed=*/0, &rng);
  Archive a = testing::ParamArchive(fx);
  a.PutInts("permute.perm", fx["perm"].get<std::vector<int64_t>>());
  layer->Load(a);
  return layer;
}

template <typename T>
void CheckFixture(double tol) {
  for (const nlohmann::json& fx : JsonFixture("all_in_one.json")["cases"]) {
    SCOPED_TRACE(fx["name"].get<std::string>());
    const auto layer = FixtureLayer<T>(fx);
    const Shape shape = ShapeOf(fx["shape"]);
    Var<T> x(TensorOf<T>(fx["x"], shape), true);
    const FlowResult<Var<T>> r = layer->Forward(x);
    EXPECT_TRUE(AllClose(r.y.value(), fx["y"], tol)) << "y";
    EXPECT_TRUE(AllClose(r.logdet.value(), fx["logdet"], tol)) << "logdet map";
    // FrEIA's log-det is per image: the sum of the map over the image's pixels.
    EXPECT_TRUE(AllClose(Sum(r.logdet.value(), {1, 2, 3}), fx["logdet_per_image"], tol))
        << "logdet per image";
    const FlowResult<Tensor<T>> inv = layer->Inverse(TensorOf<T>(fx["inverse_y"], shape));
    EXPECT_TRUE(AllClose(inv.y, fx["inverse_x"], tol)) << "inverse";
    EXPECT_TRUE(AllClose(inv.logdet, fx["inverse_logdet"], tol)) << "inverse logdet";
    const Var<T> g_y(TensorOf<T>(fx["g_y"], r.y.shape()));
    const Var<T> g_ld(TensorOf<T>(fx["g_logdet"], r.logdet.shape()));
    Backward(Add(Sum(Mul(r.y, g_y)), Sum(Mul(r.logdet, g_ld))));
    EXPECT_TRUE(AllClose(x.grad(), fx["grad_x"], tol)) << "grad x";
    const std::vector<std::string> names = layer->ParameterNames();
    const std::vector<Var<T>> params = layer->Parameters();
    ASSERT_EQ(names.size(), fx["grad_params"].size());
    for (size_t i = 0; i < names.size(); ++i) {
      ASSERT_TRUE(fx["grad_params"].contains(names[i])) << names[i];
      EXPECT_TRUE(AllClose(params[i].grad(), fx["grad_params"][names[i]], tol)) << names[i];
    }
  }
}

TEST(AllInOne, MatchesFreiaInDouble) { CheckFixture<double>(1e-10); }
TEST(AllInOne, MatchesFreiaInFloat) { CheckFixture<float>(2e-5); }

TEST(AllInOne, InitialGlobalScaleGivesTheInitialScale) {
  // FrEIA: global_scale = 2 log(exp(5 init) - 1), so 0.1 softplus_0.5(global_scale) = init.
  EXPECT_NEAR(AllInOne<double>::InitialGlobalScale(1.0), 2 * std::log(std::exp(5.0) - 1), 1e-14);
  for (double init : {1.0, 0.3, 2.5}) {
    std::mt19937_64 rng(1);
    const AllInOne<double> layer(6, {.global_affine_init = init}, 2, &rng);
    const std::vector<Var<double>> p = layer.Parameters();
    ASSERT_EQ(layer.ParameterNames()[0], "global_scale");
    ASSERT_EQ(layer.ParameterNames()[1], "global_offset");
    const Tensor<double> log_scale = AllInOne<double>::LogScale(p[0].value());
    for (int64_t c = 0; c < 6; ++c) {
      EXPECT_NEAR(std::exp(log_scale[c]), init, 1e-12 * init) << "init " << init;
      EXPECT_EQ(p[1].value()[c], 0.0);
    }
  }
}

TEST(AllInOne, SubnetHasFastFlowsShapes) {
  std::mt19937_64 rng(1);
  // C = 7: C1 = 4, C2 = 3; hidden = int(4 * 1.3) = 5; kernel 1.
  const AllInOne<double> layer(7, {.kernel = 1, .hidden_ratio = 1.3}, 2, &rng);
  EXPECT_EQ(layer.c1(), 4);
  EXPECT_EQ(layer.c2(), 3);
  const std::vector<std::string> names = layer.ParameterNames();
  const std::vector<Var<double>> p = layer.Parameters();
  ASSERT_EQ(names,
            (std::vector<std::string>{"global_scale", "global_offset", "subnet.c1.weight",
                                      "subnet.c1.bias", "subnet.c2.weight", "subnet.c2.bias"}));
  EXPECT_EQ(p[2].shape(), (Shape{5, 4, 1, 1}));
  EXPECT_EQ(p[4].shape(), (Shape{6, 5, 1, 1}));
  // PyTorch's default init for both convs: nonzero, within 1 / sqrt(fan_in).
  for (int i : {2, 3, 4, 5}) {
    const double bound = 1 / std::sqrt(i < 4 ? 4.0 : 5.0);
    double largest = 0;
    for (int64_t k = 0; k < p[i].numel(); ++k)
      largest = std::max(largest, std::abs(p[i].value()[k]));
    EXPECT_GT(largest, 0) << names[i];
    EXPECT_LE(largest, bound) << names[i];
  }
}

TEST(AllInOne, FastFlowExpandsToAllInOneBlocks) {
  const FlowSpec spec = ResolveFlowSpec("fastflow(steps=3, hidden_ratio=0.5, clamp=1.5)");
  EXPECT_EQ(FlowSpecText(spec),
            "all_in_one(kernel=3, hidden_ratio=0.5, clamp=1.5, global_affine_init=1), "
            "all_in_one(kernel=1, hidden_ratio=0.5, clamp=1.5, global_affine_init=1), "
            "all_in_one(kernel=3, hidden_ratio=0.5, clamp=1.5, global_affine_init=1)");
  const Flow<double> flow(FlowOptions{.channels = 6, .spec = "fastflow(steps=3)", .seed = 5});
  ASSERT_EQ(flow.num_layers(), 3u);
  Archive saved;
  flow.Save(&saved);
  for (size_t i = 0; i < 3; ++i) {
    const auto& layer = dynamic_cast<const AllInOne<double>&>(flow.layer(i));
    EXPECT_EQ(layer.options().kernel, i == 1 ? 1 : 3);
    EXPECT_EQ(flow.layer_type(i), "all_in_one");
    // The permutation is drawn from seed + block and saved under the block's child.
    const std::vector<int64_t> drawn = Permutation<double>(6, 5 + i).permutation();
    EXPECT_EQ(layer.permutation().permutation(), drawn);
    EXPECT_EQ(saved.GetInts(std::to_string(i) + ".all_in_one.permute.perm"), drawn);
  }
}

TEST(AllInOne, LoadRestoresThePermutation) {
  std::mt19937_64 rng(1);
  const AllInOne<double> a(8, {}, 1, &rng);
  AllInOne<double> b(8, {}, 2, &rng);
  ASSERT_NE(a.permutation().permutation(), b.permutation().permutation());
  Archive saved;
  a.Save(&saved);
  b.Load(saved);
  EXPECT_EQ(a.permutation().permutation(), b.permutation().permutation());
  const Tensor<double> x = testing::RandomNormal(Shape{1, 8, 2, 3}, 3);
  const Tensor<double> ya = a.Forward(x).y, yb = b.Forward(x).y;
  for (int64_t i = 0; i < x.numel(); ++i) EXPECT_EQ(ya[i], yb[i]);
}

std::string SpecError(const std::string& spec, int64_t channels = 4) {
  return ErrorOf<FlowSpecError>(
      [&] { Flow<float>(FlowOptions{.channels = channels, .spec = spec}); });
}

TEST(AllInOne, RefusesBadOptionsClearly) {
  const std::string kernel = SpecError("all_in_one(kernel=2)");
  EXPECT_NE(kernel.find("all_in_one: option kernel: must be odd, from 1 to 31, got 2"),
            std::string::npos)
      << kernel;
  // The fuzz target's finding (tests/fuzz/corpus/flow_spec): a kernel that would need exabytes.
  const std::string huge = SpecError("2x[actnorm, all_in_one(kernel=22000971)]");
  EXPECT_NE(huge.find("from 1 to 31, got 22000971"), std::string::npos) << huge;
  const std::string clamp = SpecError("all_in_one(clamp=0)");
  EXPECT_NE(clamp.find("all_in_one: option clamp: must be > 0, got 0"), std::string::npos) << clamp;
  const std::string ratio = SpecError("all_in_one(hidden_ratio=-1)");
  EXPECT_NE(ratio.find("option hidden_ratio: must be in (0, 64]"), std::string::npos) << ratio;
  const std::string init = SpecError("all_in_one(global_affine_init=0)");
  EXPECT_NE(init.find("option global_affine_init: must be in (0, 100]"), std::string::npos) << init;
  // C = 4: C1 = 2, int(2 * 0.4) = 0 hidden channels.
  const std::string hidden = SpecError("all_in_one(hidden_ratio=0.4)");
  EXPECT_NE(hidden.find("gives no hidden channels"), std::string::npos) << hidden;
  const std::string one = SpecError("all_in_one", 1);
  EXPECT_NE(one.find("needs at least 2 channels"), std::string::npos) << one;
  const std::string unknown = SpecError("all_in_one(kernal=3)");
  EXPECT_NE(unknown.find("kernal"), std::string::npos) << unknown;
}

}  // namespace
}  // namespace flowclas
