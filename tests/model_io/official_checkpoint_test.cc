// The released FlowCLAS checkpoints, loaded natively: a Lightning file holding the official module
// structure with random weights (tests/reference/make_official_checkpoint_fixtures.py) scores its
// features as the PyTorch model does, a bf16 or fp16 file scores as its float32 twin bit for bit,
// and every malformed file is refused naming the keys (a legacy torch.save file naming its format).
#include "model_io/official_checkpoint.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <iostream>
#include <string>
#include <utility>

#include "layers/permutation.h"
#include "tests/error_of.h"
#include "tests/json_fixtures.h"
#include "tests/temp_path.h"
#include "tests/test_data.h"

namespace flowclas::model_io {
namespace {

using testing::ErrorOf;
using testing::FixtureDir;
using testing::JsonFixture;

std::string Official(const std::string& name) { return FixtureDir() + "/official/" + name; }

// max |ours - torch| and max |ours - torch| / max(1, |torch|).
struct Diff {
  double abs = 0, rel = 0;
};
Diff Compare(const Tensor<float>& ours, const nlohmann::json& torch) {
  const std::vector<double> t = torch.get<std::vector<double>>();
  EXPECT_EQ(static_cast<size_t>(ours.numel()), t.size());
  Diff d;
  for (size_t i = 0; i < t.size() && i < static_cast<size_t>(ours.numel()); ++i) {
    const double e = std::abs(static_cast<double>(ours[i]) - t[i]);
    d.abs = std::max(d.abs, e);
    d.rel = std::max(d.rel, e / std::max(1.0, std::abs(t[i])));
  }
  return d;
}

TEST(OfficialCheckpoint, ScoresAsThePyTorchModel) {
  const auto& fx = JsonFixture("official/flowclas_tiny.json");
  const std::string path = Official("flowclas_tiny.ckpt");
  ASSERT_TRUE(IsTorchCheckpoint(path));
  const auto model = ModelFromOfficialCheckpoint(path);
  const FlowClasModelOptions& o = model->options();
  EXPECT_EQ(o.flow.channels, fx["channels"]);
  EXPECT_EQ(o.flow.blocks, fx["blocks"]);
  EXPECT_EQ(o.projection_channels, fx["projection_channels"]);
  EXPECT_EQ(o.num_classes, fx["num_classes"]);
  EXPECT_TRUE(model->initialised());
  // Block 1's permutation, as saved (module_list.4.perm).
  const auto& perm = dynamic_cast<const Permutation<float>&>(model->flow().layer(4));
  EXPECT_EQ(perm.permutation(), fx["perm_block1"].get<std::vector<int64_t>>());

  const Tensor<float> features =
      testing::TensorOf<float>(fx["features"], testing::ShapeOf(fx["features_shape"]));
  const Diff score =
      Compare(model->AnomalyScore(features, fx["score_height"], fx["score_width"]), fx["score"]);
  const Diff log_density = Compare(model->LogLikelihood(features), fx["log_density"]);
  EXPECT_LE(score.abs, 1e-4);
  EXPECT_LE(log_density.rel, 1e-4);
  std::cout << "official checkpoint: score max abs diff " << score.abs
            << ", log-density max abs diff " << log_density.abs << " (relative " << log_density.rel
            << ")\n";
}

TEST(OfficialCheckpoint, TheAlloLayoutHasNoSegmentationHead) {
  const auto model = ModelFromOfficialCheckpoint(Official("small_ok.ckpt"));
  EXPECT_EQ(model->options().flow.channels, 4);
  EXPECT_EQ(model->options().flow.blocks, 1);
  EXPECT_FALSE(model->has_segmentation_head());
  EXPECT_TRUE(model->has_projection_head());
}

TEST(OfficialCheckpoint, StrictLoadingListsEveryKey) {
  auto error = [](const std::string& name) {
    return ErrorOf<TensorFileError>([&] { ModelFromOfficialCheckpoint(Official(name)); });
  };
  const std::string blk = "model.flow_blocks.0.module_list.";
  std::string m = error("small_missing.ckpt");
  EXPECT_NE(m.find("small_missing.ckpt"), std::string::npos) << m;
  EXPECT_NE(m.find("missing keys: " + blk + "1.perm, model.base_dists.0.mu"), std::string::npos)
      << m;
  m = error("small_unexpected.ckpt");
  EXPECT_NE(
      m.find("unexpected keys: model.extra_head.weight, " + blk + "2.subnet.downsample.2.weight"),
      std::string::npos)
      << m;
  m = error("small_shapes.ckpt");
  EXPECT_NE(m.find("wrong shapes: " + blk +
                   "2.subnet.conv1.weight [2, 2, 1, 1] (expected [2, 2, 3, 3]), "
                   "model.proj_heads.0.weight [2, 5, 1, 1] (expected [2, 4, 1, 1])"),
            std::string::npos)
      << m;
  m = error("small_bad_perm.ckpt");
  EXPECT_NE(m.find(blk + "1.perm is not a permutation of 4 channels"), std::string::npos) << m;
  m = error("small_fractional_perm.ckpt");  // [0, 1.5, 2, 3]: 1.5 is no index (nor 1)
  EXPECT_NE(m.find(blk + "1.perm is not a permutation of 4 channels"), std::string::npos) << m;
  m = error("small_uninitialised.ckpt");
  EXPECT_NE(m.find(blk + "0.is_initialized is false"), std::string::npos) << m;
  // What our model cannot represent, and sizes no model has.
  m = error("small_simple_subnet.ckpt");
  EXPECT_NE(m.find("FrEIA's 'simple' subnet (" + blk + "2.subnet.net.0.weight)"), std::string::npos)
      << m;
  m = error("small_odd.ckpt");
  EXPECT_NE(m.find("C = 5 is odd"), std::string::npos) << m;
  m = error("small_huge_index.ckpt");
  EXPECT_NE(m.find("the number of flow blocks (" + blk + "*) = 33334 is outside [1, 256]"),
            std::string::npos)
      << m;
  // A Lightning-like file of something else.
  m = ErrorOf<TensorFileError>(
      [] { ModelFromOfficialCheckpoint(FixtureDir() + "/vit/rein_a.pth"); });
  EXPECT_NE(m.find("not a FlowCLAS checkpoint: no \"model.norms.0.weight\""), std::string::npos)
      << m;
}

// Features for the small (C = 4) fixtures: 1 x 4 x 3 x 5, spread over a few units.
Tensor<float> SmallFeatures() {
  Tensor<float> f(Shape{1, 4, 3, 5});
  for (int64_t i = 0; i < f.numel(); ++i) f[i] = static_cast<float>(1.5 * std::sin(0.7 * i + 0.3));
  return f;
}

bool BitForBit(const Tensor<float>& a, const Tensor<float>& b) {
  return a.shape() == b.shape() && std::memcmp(a.data(), b.data(), a.numel() * sizeof(float)) == 0;
}

// A model kept in bf16 or fp16 saves every floating tensor rounded. Widening bf16 and fp16 to
// float is exact (each of their values is a float), so the model loaded from such a file holds
// exactly the weights of its float32 twin (the same rounded values saved as float32) and scores
// bit for bit the same.
TEST(OfficialCheckpoint, HalfPrecisionFilesScoreAsTheirFloat32Twins) {
  const Tensor<float> features = SmallFeatures();
  const auto original = ModelFromOfficialCheckpoint(Official("small_ok.ckpt"));
  for (const auto& [tag, dtype] :
       {std::pair{"bf16", TensorDType::kBF16}, std::pair{"f16", TensorDType::kF16}}) {
    const std::string half = Official("small_" + std::string(tag) + ".ckpt");
    const TensorFile file = TensorFile::Open(half, {"state_dict", "model.", true});
    EXPECT_EQ(file.Info("norms.0.weight").dtype, dtype) << tag;
    EXPECT_EQ(file.Info("base_dists.0.log_normalizer").dtype, dtype) << tag;
    const auto model = ModelFromOfficialCheckpoint(half);
    const auto twin =
        ModelFromOfficialCheckpoint(Official("small_" + std::string(tag) + "_as_f32.ckpt"));
    const Tensor<float> score = model->AnomalyScore(features, 6, 10);
    EXPECT_TRUE(BitForBit(score, twin->AnomalyScore(features, 6, 10))) << tag;
    EXPECT_TRUE(BitForBit(model->LogLikelihood(features), twin->LogLikelihood(features))) << tag;
    // The rounding is real: the float32 model the file was made from scores otherwise.
    EXPECT_FALSE(BitForBit(score, original->AnomalyScore(features, 6, 10))) << tag;
  }
}

// log_normalizer = -C/2 log 2 pi (-3.6757541 for C = 4) is checked at the precision of its dtype:
// a bf16 file holds it rounded to -3.671875, and a computation in bf16 may be off by 1.4 % (the
// bound of model_io/official_checkpoint.cc: 0.0511 here); in float32 the bound is 2.1e-7 relative,
// unless the float32 value holds no more bits than a bf16 or fp16 (cast back from one).
TEST(OfficialCheckpoint, LogNormalizerIsCheckedAtItsDtypesPrecision) {
  EXPECT_NO_THROW(ModelFromOfficialCheckpoint(Official("small_bf16.ckpt")));
  EXPECT_NO_THROW(ModelFromOfficialCheckpoint(Official("small_f16.ckpt")));
  auto error = [](const std::string& name) {
    return ErrorOf<TensorFileError>([&] { ModelFromOfficialCheckpoint(Official(name)); });
  };
  // The bf16 model cast back to float32 keeps the bf16 rounding: a float32 -3.671875 holds no
  // more bits than a bf16, so it is checked at bf16's precision, and the model is the bf16 one.
  const auto cast_back = ModelFromOfficialCheckpoint(Official("small_bf16_cast_back.ckpt"));
  const Tensor<float> features = SmallFeatures();
  EXPECT_TRUE(BitForBit(
      cast_back->AnomalyScore(features, 6, 10),
      ModelFromOfficialCheckpoint(Official("small_bf16.ckpt"))->AnomalyScore(features, 6, 10)));
  // A float32 value 1e-5 relative off, which no half type holds: float32's bound.
  std::string m = error("small_f32_off_normalizer.ckpt");
  EXPECT_NE(m.find("small_f32_off_normalizer.ckpt: "), std::string::npos) << m;
  EXPECT_NE(m.find(" (F32), not -C/2 log 2 pi = -3.67575413281869 for C = 4: more than 7.76e-07 "
                   "away, the most a computation in F32 can be off by"),
            std::string::npos)
      << m;
  // C = 6's -5.5136 in bf16: off by far more than bf16 explains.
  m = error("small_bf16_bad_normalizer.ckpt");
  EXPECT_NE(m.find("model.base_dists.0.log_normalizer is -5.5 (BF16), not -C/2 log 2 pi = "
                   "-3.67575413281869 for C = 4: more than 0.0511 away, the most a computation in "
                   "BF16 can be off by"),
            std::string::npos)
      << m;
}

// A Lightning file in PyTorch's legacy serialization is a torch file (not one of our archives),
// refused with an error that names the format, the file and what to do.
TEST(OfficialCheckpoint, ALegacyTorchFileIsNamedSo) {
  const std::string path = Official("small_legacy.ckpt");
  EXPECT_TRUE(IsTorchCheckpoint(path));
  const std::string m = ErrorOf<TensorFileError>([&] { ModelFromOfficialCheckpoint(path); });
  EXPECT_NE(m.find(path + ": PyTorch's legacy (pre-1.6) serialization"), std::string::npos) << m;
  EXPECT_NE(m.find("re-save it with a current PyTorch, which writes the zip format: "
                   "torch.save(torch.load(f), f2)"),
            std::string::npos)
      << m;
}

TEST(OfficialCheckpoint, OurArchivesAreNotTorchFiles) {
  Archive a;
  a.PutInts("step", {1});
  const std::string path = ::flowclas::testing::UniqueTempPath("official_checkpoint_test.bin");
  a.Save(path);
  EXPECT_FALSE(IsTorchCheckpoint(path));
  EXPECT_FALSE(IsTorchCheckpoint(path + ".absent"));
}

}  // namespace
}  // namespace flowclas::model_io
