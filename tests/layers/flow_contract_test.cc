// The flow-layer contract, checked for every flow layer and for whole flows, in double:
//   1. Inverse(Forward(x)) == x to 1e-10;
//   2. Forward's log-det map + Inverse's (at y) == 0;
//   3. the log-det map summed over pixels == log|det J| of the full Jacobian from jets
//      (1 x C x 2 x 2 input: every pixel and channel at once, so pixel-mixing subnets count too);
//   4. gradcheck of the input and every parameter through y and the log-det map.
// Adding a flow layer = one line in kCases below.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <functional>
#include <random>

#include "graph/ops/channels.h"
#include "layers/actnorm.h"
#include "layers/affine_coupling.h"
#include "layers/all_in_one.h"
#include "layers/flow.h"
#include "layers/flow_registry.h"
#include "layers/invconv.h"
#include "layers/permutation.h"
#include "layers/spline_coupling.h"
#include "tests/gradcheck.h"
#include "tests/temp_path.h"

namespace flowclas {
namespace {

using testing::GradCheck;
using testing::RandomNormal;

struct FlowLayerCase {
  std::string name;
  int64_t channels;
  std::function<std::unique_ptr<FlowLayer<double>>(int64_t channels)> make;
};

std::mt19937_64& InitRng() {
  static std::mt19937_64 rng(42);
  return rng;
}

std::unique_ptr<FlowLayer<double>> MakeCoupling(int64_t c, SubnetKind subnet,
                                                CouplingOptions options = {}) {
  return std::make_unique<AffineCoupling<double>>(c, MakeSubnetFactory<double>(subnet, &InitRng()),
                                                  0, options);
}

const FlowLayerCase kCases[] = {
    {"Actnorm", 4, [](int64_t c) { return std::make_unique<Actnorm<double>>(c); }},
    {"Permutation", 5, [](int64_t c) { return std::make_unique<Permutation<double>>(c, 3); }},
    {"InvConv", 4, [](int64_t c) { return std::make_unique<InvConv<double>>(c, &InitRng()); }},
    {"InvConvOdd", 5, [](int64_t c) { return std::make_unique<InvConv<double>>(c, &InitRng()); }},
    {"CouplingResidual", 4, [](int64_t c) { return MakeCoupling(c, SubnetKind::kResidual); }},
    {"CouplingResidualOddChannels", 5,
     [](int64_t c) { return MakeCoupling(c, SubnetKind::kResidual); }},
    {"CouplingSimple", 4, [](int64_t c) { return MakeCoupling(c, SubnetKind::kSimple); }},
    {"CouplingScaledClamp", 4,
     [](int64_t c) {
       return MakeCoupling(c, SubnetKind::kResidual, {.clamp = 2.0, .clamp_kind = SoftClampKind::kTanhScaled});
     }},
    {"AllInOneKernel3", 4,
     [](int64_t c) {
       return std::make_unique<AllInOne<double>>(c, AllInOneOptions{.kernel = 3}, 7, &InitRng());
     }},
    {"AllInOneKernel1OddChannels", 5,
     [](int64_t c) {
       return std::make_unique<AllInOne<double>>(
           c, AllInOneOptions{.kernel = 1, .hidden_ratio = 1.5}, 8, &InitRng());
     }},
    {"SplineCoupling", 4,
     [](int64_t c) {
       return std::make_unique<SplineCoupling<double>>(
           c, MakeSubnetFactory<double>(SubnetKind::kResidual, &InitRng()), 0,
           RQSplineOptions{.bins = 4, .bound = 2, .temperature = 1.5});
     }},
    {"SplineCouplingSimpleOddChannels", 5,
     [](int64_t c) {
       const FlowLayerType& t = SplineCouplingType();
       return t.Build<double>(t.canonical({{"subnet", "simple"}}), {c, 0, 0, &InitRng()});
     }},
    {"FlowTwoBlocksResidual", 4,
     [](int64_t c) -> std::unique_ptr<FlowLayer<double>> {
       return std::make_unique<Flow<double>>(FlowOptions{.channels = c, .blocks = 2, .seed = 5});
     }},
    {"FlowTwoBlocksSimple", 4,
     [](int64_t c) -> std::unique_ptr<FlowLayer<double>> {
       return std::make_unique<Flow<double>>(
           FlowOptions{.channels = c, .blocks = 2, .subnet = SubnetKind::kSimple, .seed = 6});
     }},
    {"FlowOfEveryNewLayerFromItsSpec", 4,
     [](int64_t c) -> std::unique_ptr<FlowLayer<double>> {
       return std::make_unique<Flow<double>>(FlowOptions{
           .channels = c,
           .spec = "actnorm, invconv, all_in_one(kernel=1), spline_coupling(bins=3, bound=2)",
           .seed = 7});
     }},
};

class FlowContract : public ::testing::TestWithParam<FlowLayerCase> {
 protected:
  void SetUp() override {
    layer_ = GetParam().make(GetParam().channels);
    // Random parameters, so that no coupling is the identity and no Actnorm is trivial.
    uint64_t seed = 100;
    for (const Var<double>& p : layer_->Parameters()) {
      p.node()->value = RandomNormal(p.shape(), seed++, 0.0, 0.4);
    }
  }
  std::unique_ptr<FlowLayer<double>> layer_;
};

double MaxAbsDiff(const Tensor<double>& a, const Tensor<double>& b) {
  double m = 0;
  for (int64_t i = 0; i < a.numel(); ++i) m = std::max(m, std::abs(a[i] - b[i]));
  return m;
}

TEST_P(FlowContract, InverseUndoesForward) {
  const Tensor<double> x = RandomNormal(Shape{2, GetParam().channels, 3, 3}, 1);
  const FlowResult<Tensor<double>> fwd = layer_->Forward(x);
  ASSERT_EQ(fwd.y.shape(), x.shape());
  ASSERT_EQ(fwd.logdet.shape(), (Shape{2, 1, 3, 3}));
  const FlowResult<Tensor<double>> inv = layer_->Inverse(fwd.y);
  EXPECT_LT(MaxAbsDiff(inv.y, x), 1e-10);
  Tensor<double> sum(fwd.logdet.shape());
  for (int64_t i = 0; i < sum.numel(); ++i) sum[i] = fwd.logdet[i] + inv.logdet[i];
  EXPECT_LT(MaxAbsDiff(sum, Tensor<double>(sum.shape())), 1e-10);
}

TEST_P(FlowContract, LogdetEqualsLogAbsDetOfTheJacobian) {
  const int64_t c = GetParam().channels;
  const Tensor<double> x = RandomNormal(Shape{1, c, 2, 2}, 2);
  const int64_t n = x.numel();
  Eigen::MatrixXd jac(n, n);
  double logdet_total = 0;
  const std::vector<Tensor<JetD8>> params = ParamsAs<Tensor<JetD8>>(layer_->Parameters());
  for (int64_t c0 = 0; c0 < n; c0 += kJetChunk) {
    Tensor<JetD8> xj(x.shape());
    for (int64_t i = 0; i < n; ++i) xj[i] = JetD8(x[i]);
    for (int64_t k = c0; k < std::min(n, c0 + kJetChunk); ++k) xj[k].v[k - c0] = 1;
    const FlowResult<Tensor<JetD8>> r = layer_->Forward(xj, ParamList<Tensor<JetD8>>(params));
    for (int64_t i = 0; i < n; ++i)
      for (int64_t k = c0; k < std::min(n, c0 + kJetChunk); ++k) jac(i, k) = r.y[i].v[k - c0];
    if (c0 == 0)
      for (int64_t i = 0; i < r.logdet.numel(); ++i) logdet_total += r.logdet[i].a;
  }
  const double exact = std::log(std::abs(jac.fullPivLu().determinant()));
  EXPECT_NEAR(logdet_total, exact, 1e-9 * (1 + std::abs(exact)));
}

TEST_P(FlowContract, GradcheckOfInputAndParameters) {
  std::vector<Tensor<double>> inputs{RandomNormal(Shape{1, GetParam().channels, 2, 3}, 3)};
  for (const Var<double>& p : layer_->Parameters()) inputs.push_back(p.value().Clone());
  const FlowLayer<double>& layer = *layer_;
  auto f = [&layer](const auto& in) {
    using X = std::decay_t<decltype(in[0])>;
    const FlowResult<X> r = layer.Forward(in[0], ParamList<X>(in.data() + 1, in.size() - 1));
    return Concat({r.y, r.logdet}, 1);
  };
  EXPECT_TRUE(GradCheck(f, inputs));
  auto inverse = [&layer](const auto& in) {
    using X = std::decay_t<decltype(in[0])>;
    const FlowResult<X> r = layer.Inverse(in[0], ParamList<X>(in.data() + 1, in.size() - 1));
    return Concat({r.y, r.logdet}, 1);
  };
  EXPECT_TRUE(GradCheck(inverse, inputs));
}

TEST_P(FlowContract, SaveLoadRestoresTheMap) {
  const std::string path =
      ::flowclas::testing::UniqueTempPath("flow_contract_" + GetParam().name + ".bin");
  Archive a;
  layer_->Save(&a);
  a.Save(path);
  std::unique_ptr<FlowLayer<double>> other = GetParam().make(GetParam().channels);
  other->Load(Archive::Load(path));
  const Tensor<double> x = RandomNormal(Shape{1, GetParam().channels, 3, 2}, 4);
  // Bit equality on every CPU and backend: the load restores every parameter bit (a copy, no
  // arithmetic), and then it is one computation on one input in one process (same backend, same
  // threads). Every tensor and scratch buffer is 64-byte aligned (graph/aligned_buffer.h), so no
  // kernel's path depends on where the two layers' buffers lie.
  EXPECT_EQ(MaxAbsDiff(layer_->Forward(x).y, other->Forward(x).y), 0.0);
}

INSTANTIATE_TEST_SUITE_P(AllFlowLayers, FlowContract, ::testing::ValuesIn(kCases),
                         [](const auto& info) { return info.param.name; });

}  // namespace
}  // namespace flowclas
