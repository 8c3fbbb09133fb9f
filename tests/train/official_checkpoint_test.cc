// The released FlowCLAS checkpoints, loaded natively: a Lightning file holding the official module
// structure with random weights (tests/reference/make_official_checkpoint_fixtures.py) scores its
// features as the PyTorch model does, and every malformed file is refused naming the keys (a legacy
// torch.save file naming its format).
#include "train/official_checkpoint.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>
#include <string>

#include "layers/permutation.h"
#include "tests/error_of.h"
#include "tests/json_fixtures.h"
#include "tests/test_data.h"

namespace flowclas::train {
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
  const std::string path = ::testing::TempDir() + "/official_checkpoint_test.bin";
  a.Save(path);
  EXPECT_FALSE(IsTorchCheckpoint(path));
  EXPECT_FALSE(IsTorchCheckpoint(path + ".absent"));
}

}  // namespace
}  // namespace flowclas::train
