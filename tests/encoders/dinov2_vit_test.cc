#include "encoders/dinov2_vit.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <string>

#include "encoders/pos_embed_resample.h"
#include "graph/ops/norm_layers.h"
#include "tests/json_fixtures.h"
#include "tests/placement.h"
#include "tests/test_data.h"

namespace flowclas::encoders {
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

// Block 0 of model "a" written out directly (double, plain loops, every query against every key
// at once): the patch embedding, the resampled position embedding, pre-norm attention and MLP.
// The reference for inputs longer than one of RunBlock's 256-query attention blocks.
Tensor<double> DirectBlock0(const TensorFile& f, const VitConfig& c, const Tensor<double>& x) {
  const int64_t d = c.embed_dim, p = c.patch, h = x.dim(2) / p, w = x.dim(3) / p, np = h * w,
                n = 1 + np, heads = c.heads, dh = d / heads, hid = c.mlp_hidden;
  std::map<std::string, Tensor<double>> weights;  // each read once
  auto get = [&](const std::string& k) -> const Tensor<double>& {
    auto it = weights.find(k);
    return it != weights.end() ? it->second : weights.emplace(k, f.Get<double>(k)).first->second;
  };
  const Tensor<double> pos = get("pos_embed"), cls = get("cls_token"),
                       pw = get("patch_embed.proj.weight"), pb = get("patch_embed.proj.bias");
  const int m = static_cast<int>(std::lround(std::sqrt(double(pos.dim(1) - 1))));
  Tensor<double> grid(Shape{int64_t{m} * m, d});
  for (int64_t i = 0; i < grid.numel(); ++i) grid[i] = pos[d + i];
  const Tensor<double> gp = ResamplePosEmbed(grid, m, static_cast<int>(h), static_cast<int>(w),
                                             c.interpolate_offset, c.interpolate_antialias);
  std::vector<std::vector<double>> t(n, std::vector<double>(d));
  for (int64_t j = 0; j < d; ++j) t[0][j] = cls[j] + pos[j];
  for (int64_t k = 0; k < np; ++k)
    for (int64_t j = 0; j < d; ++j) {
      double v = pb[j] + gp[k * d + j];
      for (int64_t ch = 0; ch < 3; ++ch)
        for (int64_t ky = 0; ky < p; ++ky)
          for (int64_t kx = 0; kx < p; ++kx)
            v += pw[((j * 3 + ch) * p + ky) * p + kx] *
                 x.at(0, ch, (k / w) * p + ky, (k % w) * p + kx);
      t[1 + k][j] = v;
    }
  const std::string b = "blocks.0.";
  auto layer_norm = [&](const std::vector<double>& v, const std::string& name) {
    const Tensor<double>& g = get(b + name + ".weight");
    const Tensor<double>& be = get(b + name + ".bias");
    double mean = 0, var = 0;
    for (double e : v) mean += e / d;
    for (double e : v) var += (e - mean) * (e - mean) / d;
    std::vector<double> out(d);
    for (int64_t j = 0; j < d; ++j) out[j] = (v[j] - mean) / std::sqrt(var + 1e-6) * g[j] + be[j];
    return out;
  };
  auto linear = [&](const std::vector<double>& v, const std::string& name, int64_t out_dim) {
    const Tensor<double>& wt = get(b + name + ".weight");
    const Tensor<double>& bias = get(b + name + ".bias");
    std::vector<double> out(out_dim);
    for (int64_t o = 0; o < out_dim; ++o) {
      out[o] = bias[o];
      for (size_t i = 0; i < v.size(); ++i) out[o] += wt[o * v.size() + i] * v[i];
    }
    return out;
  };
  std::vector<std::vector<double>> qkv(n);
  for (int64_t i = 0; i < n; ++i) qkv[i] = linear(layer_norm(t[i], "norm1"), "attn.qkv", 3 * d);
  const Tensor<double>& ls1 = get(b + "ls1.gamma");
  const Tensor<double>& ls2 = get(b + "ls2.gamma");
  std::vector<std::vector<double>> u = t;
  for (int64_t i = 0; i < n; ++i) {
    std::vector<double> o(d, 0.0), s(n);
    for (int64_t hh = 0; hh < heads; ++hh) {
      double mx = -1e300, sum = 0;
      for (int64_t k = 0; k < n; ++k) {
        s[k] = 0;
        for (int64_t e = 0; e < dh; ++e) s[k] += qkv[i][hh * dh + e] * qkv[k][d + hh * dh + e];
        s[k] /= std::sqrt(double(dh));
        mx = std::max(mx, s[k]);
      }
      for (int64_t k = 0; k < n; ++k) sum += (s[k] = std::exp(s[k] - mx));
      for (int64_t k = 0; k < n; ++k)
        for (int64_t e = 0; e < dh; ++e) o[hh * dh + e] += s[k] / sum * qkv[k][2 * d + hh * dh + e];
    }
    const std::vector<double> a = linear(o, "attn.proj", d);
    for (int64_t j = 0; j < d; ++j) u[i][j] += ls1[j] * a[j];
    std::vector<double> hidden = linear(layer_norm(u[i], "norm2"), "mlp.fc1", hid);
    for (double& e : hidden) e = 0.5 * e * (1 + std::erf(e / std::sqrt(2.0)));
    const std::vector<double> mlp = linear(hidden, "mlp.fc2", d);
    for (int64_t j = 0; j < d; ++j) u[i][j] += ls2[j] * mlp[j];
  }
  Tensor<double> out(Shape{1, d, h, w});
  for (int64_t j = 0; j < d; ++j)
    for (int64_t k = 0; k < np; ++k) out[j * np + k] = u[1 + k][j];
  return out;
}

// 601 tokens: three query blocks of attention (256, 256, 89) on every head.
TEST(Dinov2Vit, AttentionOverSeveralQueryBlocksMatchesTheDirectComputation) {
  const VitConfig c = TinyConfig(false);
  const TensorFile f = TensorFile::Open(Vit("vit_a.pth"));
  const Tensor<double> x = Input<double>(1, 14 * 20, 14 * 30);
  const Tensor<double> ref = DirectBlock0(f, c, x);
  Tensor<float> xf(x.shape());
  for (int64_t i = 0; i < x.numel(); ++i) xf[i] = static_cast<float>(x[i]);
  const Tensor<double> ours = Dinov2Vit<double>(c, f).Forward(x, VitTap::Block(0));
  const Tensor<float> ours_f = Dinov2Vit<float>(c, f).Forward(xf, VitTap::Block(0));
  double e = 0, ef = 0;
  for (int64_t i = 0; i < ref.numel(); ++i) {
    const double r = std::max(1.0, std::abs(ref[i]));
    e = std::max(e, std::abs(ours[i] - ref[i]) / r);
    ef = std::max(ef, std::abs(ours_f[i] - ref[i]) / r);
  }
  EXPECT_LE(e, 1e-10);
  EXPECT_LE(ef, 1e-4);
  std::cout << "601 tokens: max relative error " << e << " (double), " << ef << " (float)\n";
}

// The ViT's LayerNorm is graph/ops' LayerNormRows: ChannelLayerNorm of the token rows as an
// [n, D] tensor, to rounding, in place too.
template <typename S>
void ExpectLayerNormRowsIsChannelLayerNorm() {
  const int64_t n = 37, d = 48;
  Tensor<S> x(Shape{n, d}), w(Shape{d}), b(Shape{d});
  for (int64_t i = 0; i < x.numel(); ++i) x[i] = S(3 * std::sin(0.7 * i) + 0.5);
  for (int64_t j = 0; j < d; ++j) w[j] = S(1 + 0.1 * std::cos(j)), b[j] = S(0.01 * j);
  const Tensor<S> expected = ChannelLayerNorm(x, w, b, 1e-6);
  Tensor<S> y(x.shape());
  LayerNormRows(x.data(), n, d, w.data(), b.data(), 1e-6, y.data());
  LayerNormRows(x.data(), n, d, w.data(), b.data(), 1e-6, x.data());
  const double tol = 4 * std::numeric_limits<S>::epsilon();
  for (int64_t i = 0; i < y.numel(); ++i) {
    ASSERT_NEAR(y[i], expected[i], tol * std::max(1.0, std::abs(double(expected[i])))) << i;
    ASSERT_EQ(x[i], y[i]) << i;
  }
}

TEST(Dinov2Vit, LayerNormIsTheGraphsLayerNorm) {
  ExpectLayerNormRowsIsChannelLayerNorm<float>();
  ExpectLayerNormRowsIsChannelLayerNorm<double>();
}

// One computation, one result: the forward's bits do not depend on where the heap puts its
// buffers or where the main thread's stack starts (they did: Eigen's vectorised sums, exp and erf
// split a buffer by its address; graph/aligned_buffer.h). Registers, Rein, the resampled position
// embedding and two query blocks of attention (301 and 305 tokens) all run.
TEST(Dinov2Vit, ForwardDoesNotDependOnWhereItsMemoryLies) {
  const TensorFile f = TensorFile::Open(Vit("vit_a.pth"));
  Dinov2Vit<float> a(TinyConfig(false), f);
  a.LoadRein(TensorFile::Open(Vit("rein_a.pth"), {"state_dict", "backbone.reins.", false}));
  const Dinov2Vit<float> b(TinyConfig(true), TensorFile::Open(Vit("vit_b.pth")));
  const Tensor<float> x = Input<float>(2, 14 * 20, 14 * 15);
  testing::ExpectPlacementIndependent([&] {
    return testing::BytesOf(a.Forward(x, VitTap::LastBlockNorm())) +
           testing::BytesOf(b.Forward(x, VitTap::LastBlock()));
  });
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
}  // namespace flowclas::encoders
