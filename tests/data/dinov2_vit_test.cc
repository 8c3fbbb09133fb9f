#include "data/dinov2_vit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>

#include "data/pos_embed_resample.h"
#include "tests/json_fixtures.h"
#include "tests/test_data.h"

namespace flowclas::data {
namespace {

using testing::FixtureDir;
using testing::JsonFixture;

std::string Vit(const std::string& name) { return FixtureDir() + "/vit/" + name; }

// The fixture's configuration (tests/reference/make_vit_fixtures.py): D 32, 2 heads, MLP 64,
// 2 blocks; model "b" has 4 registers and the antialiased size mode.
VitConfig TinyConfig(bool registers) {
  const auto& fx = JsonFixture("vit/vit_outputs.json");
  VitConfig c;
  c.embed_dim = fx["embed_dim"];
  c.depth = fx["depth"];
  c.heads = fx["heads"];
  c.mlp_hidden = fx["mlp_hidden"];
  if (registers) {
    c.registers = fx["registers"];
    c.interpolate_offset = 0.0;
    c.interpolate_antialias = true;
  }
  return c;
}

// The fixture's input: sin(0.37 (y W + x) + 1.3 c + 0.7 b) * 1.5.
template <typename S>
Tensor<S> Input(int64_t b, int64_t h, int64_t w) {
  Tensor<S> x(Shape{b, 3, h, w});
  for (int64_t bi = 0; bi < b; ++bi)
    for (int64_t c = 0; c < 3; ++c)
      for (int64_t y = 0; y < h; ++y)
        for (int64_t xx = 0; xx < w; ++xx)
          x.at(bi, c, y, xx) = static_cast<S>(
              std::sin(0.37 * static_cast<double>(y * w + xx) + 1.3 * c + 0.7 * bi) * 1.5);
  return x;
}

// max |ours - ref| / max(1, |ref|)
template <typename S>
double MaxError(const Tensor<S>& ours, const nlohmann::json& ref) {
  const std::vector<double> r = ref.get<std::vector<double>>();
  EXPECT_EQ(static_cast<size_t>(ours.numel()), r.size());
  double e = 0;
  for (size_t i = 0; i < r.size() && i < static_cast<size_t>(ours.numel()); ++i)
    e = std::max(e, std::abs(static_cast<double>(ours[i]) - r[i]) / std::max(1.0, std::abs(r[i])));
  return e;
}

template <typename S>
void CheckModel(const std::string& model, const Dinov2Vit<S>& vit, double tol) {
  const auto& fx = JsonFixture("vit/vit_outputs.json");
  int cases = 0;
  double worst = 0;
  for (const auto& c : fx["cases"]) {
    if (c["model"] != model) continue;
    ++cases;
    const Tensor<S> x = Input<S>(c["batch"], c["height"], c["width"]);
    const std::string what =
        model + " " + std::to_string(int(c["height"])) + "x" + std::to_string(int(c["width"]));
    const Tensor<S> last = vit.Forward(x, VitTap::LastBlock());
    EXPECT_EQ(last.shape(), testing::ShapeOf(c["shape"])) << what;
    const double e[3] = {MaxError(last, c["last_block"]),
                         MaxError(vit.Forward(x, VitTap::LastBlockNorm()), c["last_block_norm"]),
                         MaxError(vit.Forward(x, VitTap::Block(0)), c["block0"])};
    EXPECT_LE(e[0], tol) << what << " last_block";
    EXPECT_LE(e[1], tol) << what << " last_block_norm";
    EXPECT_LE(e[2], tol) << what << " block0";
    worst = std::max({worst, e[0], e[1], e[2]});
  }
  EXPECT_EQ(cases, 3) << model;
  std::cout << "model " << model << " (" << sizeof(S) * 8 << "-bit): max relative error " << worst
            << " (tolerance " << tol << ")\n";
}

TEST(Dinov2Vit, MatchesPyTorchInFloat) {
  Dinov2Vit<float> a(TinyConfig(false), TensorFile::Open(Vit("vit_a.pth")));
  CheckModel("a", a, 1e-4);
  Dinov2Vit<float> b(TinyConfig(true), TensorFile::Open(Vit("vit_b.pth")));
  CheckModel("b", b, 1e-4);
  a.LoadRein(TensorFile::Open(Vit("rein_a.pth"), {"state_dict", "backbone.reins.", false}));
  EXPECT_TRUE(a.has_rein());
  CheckModel("a_rein", a, 1e-4);
}

TEST(Dinov2Vit, MatchesPyTorchInDouble) {
  Dinov2Vit<double> a(TinyConfig(false), TensorFile::Open(Vit("vit_a.pth")));
  CheckModel("a", a, 1e-10);
  Dinov2Vit<double> b(TinyConfig(true), TensorFile::Open(Vit("vit_b.pth")));
  CheckModel("b", b, 1e-10);
  a.LoadRein(TensorFile::Open(Vit("rein_a.pth"), {"state_dict", "backbone.reins.", false}));
  CheckModel("a_rein", a, 1e-10);
}

TEST(Dinov2Vit, ReadsTheHuggingFaceNaming) {
  Dinov2Vit<double> hf(TinyConfig(false), TensorFile::Open(Vit("vit_a_hf.safetensors")));
  CheckModel("a", hf, 1e-10);
}

TEST(Dinov2Vit, LoadingIsStrict) {
  // The register model's file lacks nothing for a register-free config but has one key too many.
  try {
    Dinov2Vit<float> wrong(TinyConfig(false), TensorFile::Open(Vit("vit_b.pth")));
    ADD_FAILURE() << "expected an error";
  } catch (const TensorFileError& e) {
    EXPECT_NE(std::string(e.what()).find("unexpected keys: register_tokens"), std::string::npos)
        << e.what();
  }
  VitConfig wide = TinyConfig(false);
  wide.mlp_hidden = 128;
  wide.depth = 3;
  try {
    Dinov2Vit<float> wrong(wide, TensorFile::Open(Vit("vit_a.pth")));
    ADD_FAILURE() << "expected an error";
  } catch (const TensorFileError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("missing keys: blocks.2.norm1.weight"), std::string::npos) << m;
    EXPECT_NE(m.find("blocks.0.mlp.fc1.weight [64, 32] (expected [128, 32])"), std::string::npos)
        << m;
  }
  Dinov2Vit<float> b(TinyConfig(true), TensorFile::Open(Vit("vit_b.pth")));
  EXPECT_THROW(
      b.LoadRein(TensorFile::Open(Vit("rein_a.pth"), {"state_dict", "backbone.reins.", false})),
      std::invalid_argument);
}

TEST(Dinov2Vit, RefusesInputsNotMultiplesOfThePatch) {
  Dinov2Vit<float> a(TinyConfig(false), TensorFile::Open(Vit("vit_a.pth")));
  EXPECT_THROW(a.Forward(Tensor<float>(Shape{1, 3, 30, 42})), std::invalid_argument);
  EXPECT_THROW(a.Forward(Tensor<float>(Shape{1, 3, 28, 28}), VitTap::Block(2)),
               std::invalid_argument);
}

TEST(VitConfig, PresetsAndTaps) {
  const VitConfig l = VitConfig::Preset("vitl14");
  EXPECT_EQ(l.embed_dim, 1024);
  EXPECT_EQ(l.depth, 24);
  EXPECT_EQ(l.heads, 16);
  EXPECT_EQ(l.mlp_hidden, 4096);
  const VitConfig s = VitConfig::Preset("vits14_reg");
  EXPECT_EQ(s.registers, 4);
  EXPECT_TRUE(s.interpolate_antialias);
  EXPECT_THROW(VitConfig::Preset("vitg14"), std::invalid_argument);
  EXPECT_EQ(VitTap::Parse("block=3").block, 3);
  EXPECT_TRUE(VitTap::Parse("last_block_norm").norm);
  EXPECT_THROW(VitTap::Parse("last"), std::invalid_argument);
}

// The offset mode resamples even an axis whose size does not change; the antialiased size mode
// is then the identity.
TEST(PosEmbedResample, ScaleFactorNotSizeRatio) {
  const std::vector<double> w = BicubicWeights<double>(3, 3, 0.1, false);
  EXPECT_GT(std::abs(w[4] - 1.0), 1e-3);
  const std::vector<double> id = BicubicWeights<double>(3, 3, 0.0, true);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) EXPECT_NEAR(id[i * 3 + j], i == j ? 1.0 : 0.0, 1e-15);
  for (int i = 0; i < 5; ++i) {
    double sum = 0;
    for (int j = 0; j < 3; ++j) sum += BicubicWeights<double>(3, 5, 0.1, false)[i * 3 + j];
    EXPECT_NEAR(sum, 1.0, 1e-12);
  }
}

}  // namespace
}  // namespace flowclas::data
