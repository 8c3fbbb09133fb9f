// InvConv (layers/invconv.h): Glow's LU 1x1 convolution against PyTorch's transcription of
// openai/glow (tests/reference/make_invconv_fixtures.py) in both directions, outputs and every
// gradient, 1e-10 in double and float tolerance in float; Glow's initialisation (W0 = Q of a
// Gaussian's QR, orthogonal, |det W0| = 1); saving and loading P and the signs; corrupt ones
// refused.
#include "layers/invconv.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/QR>
#include <random>

#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "layers/flow.h"
#include "tests/error_of.h"
#include "tests/gradcheck.h"
#include "tests/json_fixtures.h"
#include "tests/temp_path.h"

namespace flowclas {
namespace {

using testing::AllClose;
using testing::JsonFixture;
using testing::ShapeOf;
using testing::TensorOf;

Archive FixtureArchive(const nlohmann::json& fx) {
  Archive a = testing::ParamArchive(fx);
  a.PutInts("perm", fx["perm"].get<std::vector<int64_t>>());
  a.PutInts("sign", fx["sign"].get<std::vector<int64_t>>());
  return a;
}

// One direction of the layer at the fixture's input `in`, against its outputs and gradients.
template <typename T>
void CheckDirection(const InvConv<T>& layer, const nlohmann::json& fx, bool inverse, double tol) {
  const std::string suffix = inverse ? "_inv" : "";
  layer.ZeroGrad();
  Var<T> in(TensorOf<T>(fx[inverse ? "v" : "x"], ShapeOf(fx["shape"])), true);
  const FlowResult<Var<T>> r = inverse ? layer.Inverse(in) : layer.Forward(in);
  EXPECT_TRUE(AllClose(r.y.value(), fx[inverse ? "x_inv" : "y"], tol)) << "output" << suffix;
  EXPECT_TRUE(AllClose(r.logdet.value(), fx["logdet" + suffix], tol)) << "logdet" << suffix;
  const Var<T> g_y(TensorOf<T>(fx[inverse ? "g_x_inv" : "g_y"], r.y.shape()));
  const Var<T> g_ld(TensorOf<T>(fx["g_logdet" + suffix], r.logdet.shape()));
  Backward(Add(Sum(Mul(r.y, g_y)), Sum(Mul(r.logdet, g_ld))));
  EXPECT_TRUE(AllClose(in.grad(), fx[inverse ? "grad_v" : "grad_x"], tol)) << "input" << suffix;
  const std::vector<std::string> names = layer.ParameterNames();
  const std::vector<Var<T>> params = layer.Parameters();
  ASSERT_EQ(names, (std::vector<std::string>{"l", "u", "log_s"}));
  for (size_t i = 0; i < names.size(); ++i)
    EXPECT_TRUE(AllClose(params[i].grad(), fx["grad_params" + suffix][names[i]], tol))
        << names[i] << suffix;
}

template <typename T>
void CheckAgainstGlow(double tol) {
  const nlohmann::json& fx = JsonFixture("invconv.json");
  std::mt19937_64 rng(0);
  InvConv<T> layer(fx["channels"].get<int64_t>(), &rng);
  layer.Load(FixtureArchive(fx));
  CheckDirection(layer, fx, /*inverse=*/false, tol);
  CheckDirection(layer, fx, /*inverse=*/true, tol);
}

TEST(InvConv, MatchesGlowInDouble) { CheckAgainstGlow<double>(1e-10); }
TEST(InvConv, MatchesGlowInFloat) { CheckAgainstGlow<float>(2e-5); }

Eigen::MatrixXd WeightOf(const InvConv<double>& layer) {
  const std::vector<Var<double>> p = layer.Parameters();
  const Tensor<double> w =
      LuWeight(p[0].value(), p[1].value(), p[2].value(), layer.fixed_factors());
  return w.Matrix(w.dim(0), w.dim(1));
}

TEST(InvConv, InitialisesAsGlowDoesToAnOrthogonalWeight) {
  for (int64_t c : {1, 6, 64}) {
    std::mt19937_64 rng(c), same(c);
    const InvConv<double> layer(c, &rng);
    const Eigen::MatrixXd w0 = WeightOf(layer);
    // W0 = P L U is the Q of the QR decomposition of the C x C Gaussian the rng gave, row by row.
    std::normal_distribution<double> normal;
    Eigen::MatrixXd gaussian(c, c);
    for (int64_t i = 0; i < c; ++i)
      for (int64_t j = 0; j < c; ++j) gaussian(i, j) = normal(same);
    const Eigen::MatrixXd q = Eigen::HouseholderQR<Eigen::MatrixXd>(gaussian).householderQ();
    EXPECT_LT((w0 - q).cwiseAbs().maxCoeff(), 1e-12) << c;
    EXPECT_EQ(rng(), same()) << "the layer draws exactly C * C normals";
    EXPECT_LT((w0.transpose() * w0 - Eigen::MatrixXd::Identity(c, c)).cwiseAbs().maxCoeff(), 1e-12)
        << c;
    EXPECT_NEAR(std::abs(w0.fullPivLu().determinant()), 1.0, 1e-12) << c;
    // The log-det is sum log_s = log |det W0| = 0.
    const Tensor<double> logdet = layer.Forward(testing::RandomNormal(Shape{1, c, 2, 2}, 1)).logdet;
    for (int64_t i = 0; i < logdet.numel(); ++i) EXPECT_NEAR(logdet[i], 0.0, 1e-12) << c;
    // Partial pivoting: every entry of L is at most 1 in magnitude.
    const Tensor<double>& l = layer.Parameters()[0].value();
    for (int64_t i = 0; i < l.numel(); ++i) EXPECT_LE(std::abs(l[i]), 1.0 + 1e-15);
  }
}

TEST(InvConv, FloatLayerInitialisesToTheDoubleOnesValuesRounded) {
  std::mt19937_64 rng_d(5), rng_f(5);
  const InvConv<double> d(8, &rng_d);
  const InvConv<float> f(8, &rng_f);
  EXPECT_EQ(d.fixed_factors().perm, f.fixed_factors().perm);
  EXPECT_EQ(d.fixed_factors().sign, f.fixed_factors().sign);
  for (size_t k = 0; k < 3; ++k)
    for (int64_t i = 0; i < d.Parameters()[k].numel(); ++i)
      EXPECT_EQ(f.Parameters()[k].value()[i], static_cast<float>(d.Parameters()[k].value()[i]));
}

TEST(InvConv, SaveAndLoadRestoreThePermutationAndTheSigns) {
  std::mt19937_64 rng(11);
  const InvConv<double> saved(6, &rng);
  InvConv<double> loaded(6, &rng);  // another draw: another P and other signs
  ASSERT_NE(loaded.fixed_factors().perm, saved.fixed_factors().perm);
  const std::string path = testing::UniqueTempPath("invconv.bin");
  Archive a;
  saved.Save(&a);
  a.Save(path);
  loaded.Load(Archive::Load(path));
  EXPECT_EQ(loaded.fixed_factors().perm, saved.fixed_factors().perm);
  EXPECT_EQ(loaded.fixed_factors().sign, saved.fixed_factors().sign);
  const Tensor<double> x = testing::RandomNormal(Shape{2, 6, 3, 2}, 3);
  const Tensor<double> y_saved = saved.Forward(x).y, y_loaded = loaded.Forward(x).y;
  for (int64_t i = 0; i < x.numel(); ++i) EXPECT_EQ(y_loaded[i], y_saved[i]);
}

TEST(InvConv, RefusesACorruptPermutationOrSignAndKeepsItsOwn) {
  std::mt19937_64 rng(12);
  InvConv<double> layer(4, &rng);
  const LuFixedFactors before = layer.fixed_factors();
  auto load_with = [&](const std::string& name, std::vector<int64_t> values) {
    Archive a;
    layer.Save(&a);
    a.PutInts(name, std::move(values));
    return testing::ErrorOf<ArchiveError>([&] { layer.Load(a); });
  };
  std::string e = load_with("perm", {0, 1, 1, 3});
  EXPECT_NE(e.find("InvConv: perm is not a permutation of 4 channels"), std::string::npos) << e;
  e = load_with("perm", {0, 1, 2, 4});
  EXPECT_NE(e.find("perm is not a permutation of 4 channels"), std::string::npos) << e;
  e = load_with("perm", {0, 1, 2});
  EXPECT_NE(e.find("perm is not a permutation of 4 channels"), std::string::npos) << e;
  e = load_with("sign", {1, 0, -1, 1});
  EXPECT_NE(e.find("InvConv: sign is not 4 entries of +1 or -1"), std::string::npos) << e;
  EXPECT_EQ(layer.fixed_factors().perm, before.perm);
  EXPECT_EQ(layer.fixed_factors().sign, before.sign);
  // Inside a flow the message names the layer's place.
  Flow<double> flow(FlowOptions{.channels = 4, .spec = "glow(blocks=2)", .seed = 1});
  Archive a;
  flow.Save(&a);
  a.PutInts("1.invconv.perm", {3, 3, 3, 3});
  e = testing::ErrorOf<ArchiveError>([&] { flow.Load(a); });
  EXPECT_NE(e.find("InvConv '1.invconv': perm is not a permutation of 4 channels"),
            std::string::npos)
      << e;
}

TEST(InvConv, RefusesNoChannels) {
  std::mt19937_64 rng(0);
  const std::string e =
      testing::ErrorOf<std::invalid_argument>([&] { InvConv<float> layer(0, &rng); });
  EXPECT_NE(e.find("InvConv: needs at least 1 channel, got 0"), std::string::npos) << e;
}

}  // namespace
}  // namespace flowclas
