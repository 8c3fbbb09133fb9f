#include "encoders/dinov2_encoder.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "encoders/encoder_factory.h"
#include "tests/json_fixtures.h"
#include "tests/test_data.h"

namespace flowclas::encoders {
namespace {

using testing::FixtureDir;

std::string Vit(const std::string& name) { return FixtureDir() + "/vit/" + name; }

cv::Mat Image(int h, int w) {
  cv::Mat m(h, w, CV_8UC3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      m.at<cv::Vec3b>(y, x) =
          cv::Vec3b((7 * x + 3 * y) % 256, (5 * x * y + 11) % 256, (x ^ y) % 256);
  return m;
}

TEST(Dinov2Encoder, SpecOpensTheNativeEncoderWithReinAndDefaultTap) {
  auto enc =
      OpenEncoder("dinov2:custom:" + Vit("vit_a.pth") + ",heads=2,rein=" + Vit("rein_a.pth"));
  EXPECT_EQ(enc->channels(), 32);
  EXPECT_EQ(enc->stride(), 14);
  EXPECT_EQ(enc->input_multiple(), 14);
  EXPECT_EQ(enc->name(), "dinov2:custom+rein:last_block");
  auto* d = dynamic_cast<Dinov2Encoder*>(enc.get());
  ASSERT_NE(d, nullptr);
  EXPECT_TRUE(d->vit().has_rein());
  EXPECT_EQ(d->vit().config().depth, 2);
  EXPECT_EQ(d->vit().config().mlp_hidden, 64);
  EXPECT_FALSE(d->tap().norm);
  // An image of 30 x 40 is padded to 42 x 42: a 3 x 3 grid.
  const Tensor<float> f = enc->Encode({Image(30, 40), Image(30, 40)});
  EXPECT_EQ(f.shape(), Shape({2, 32, 3, 3}));
  EXPECT_EQ(enc->FeatureSize(cv::Size(40, 30)), cv::Size(3, 3));
  for (int64_t i = 0; i < f.numel(); ++i) ASSERT_TRUE(std::isfinite(f[i]));
}

TEST(Dinov2Encoder, NormalisesWithImageNetStatisticsAndPadsBlack) {
  auto enc = OpenEncoder("dinov2:custom:" + Vit("vit_b.pth") + ",heads=2,tap=block=0");
  auto* d = dynamic_cast<Dinov2Encoder*>(enc.get());
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->vit().config().registers, 4);
  EXPECT_TRUE(d->vit().config().interpolate_antialias);
  cv::Mat img(20, 28, CV_8UC3, cv::Scalar(255, 128, 0));
  const Tensor<float> x = d->Preprocess({img});
  ASSERT_EQ(x.shape(), Shape({1, 3, 28, 28}));
  // Padding: 8 rows, 4 above and 4 below; a padded pixel is black before normalisation.
  EXPECT_NEAR(x.at(0, 0, 0, 0), -0.485f / 0.229f, 1e-5);
  EXPECT_NEAR(x.at(0, 0, 4, 0), (1.f - 0.485f) / 0.229f, 1e-5);
  EXPECT_NEAR(x.at(0, 1, 4, 0), (128.f / 255.f - 0.456f) / 0.224f, 1e-5);
  EXPECT_NEAR(x.at(0, 2, 23, 27), (0.f - 0.406f) / 0.225f, 1e-5);
  EXPECT_NEAR(x.at(0, 0, 24, 0), -0.485f / 0.229f, 1e-5);
  // Encode == Forward of the preprocessed batch at the chosen tap.
  const Tensor<float> f = enc->Encode({img}), g = d->vit().Forward(x, VitTap::Block(0));
  ASSERT_EQ(f.shape(), g.shape());
  for (int64_t i = 0; i < f.numel(); ++i) ASSERT_EQ(f[i], g[i]);
}

TEST(Dinov2Encoder, HuggingFaceSafetensorsGiveTheSameFeatures) {
  auto a = OpenEncoder("dinov2:custom:" + Vit("vit_a.pth") + ",heads=2,tap=last_block_norm");
  auto b = OpenEncoder("dinov2,heads=2:custom:" + Vit("vit_a_hf.safetensors"));
  const Tensor<float> fa = a->Encode({Image(28, 42)}), fb = b->Encode({Image(28, 42)});
  ASSERT_EQ(fa.shape(), fb.shape());
  for (int64_t i = 0; i < fa.numel(); ++i) ASSERT_NEAR(fa[i], fb[i], 1e-6);
}

// mmengine checkpoints pickle objects of their own beside the state dict: they are skipped as
// inert placeholders, and the Rein tensors are the same.
TEST(Dinov2Encoder, ReadsReinFromAnMmengineCheckpoint) {
  const std::string base = "dinov2:custom:" + Vit("vit_a.pth") + ",heads=2,rein=";
  auto a = OpenEncoder(base + Vit("rein_a.pth"));
  auto b = OpenEncoder(base + Vit("rein_mmengine.pth"));
  const Tensor<float> fa = a->Encode({Image(28, 42)}), fb = b->Encode({Image(28, 42)});
  ASSERT_EQ(fa.shape(), fb.shape());
  for (int64_t i = 0; i < fa.numel(); ++i) ASSERT_EQ(fa[i], fb[i]);
}

TEST(Dinov2Encoder, ClearErrors) {
  auto expect = [](const std::string& spec, const std::string& part) {
    try {
      OpenEncoder(spec);
      ADD_FAILURE() << spec;
    } catch (const std::exception& e) {
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos) << e.what();
    }
  };
  expect("dinov2:" + Vit("vit_a.pth"), "expected dinov2:MODEL:WEIGHTS");
  expect("dinov2:vits14:" + Vit("vit_a.pth"), "not vits14");
  expect("dinov2:custom:" + Vit("vit_a.pth"), "heads=");
  expect("dinov2:custom:" + Vit("vit_a.pth") + ",heads=2,colour=1", "unknown option \"colour\"");
  expect("dinov2:custom:" + Vit("vit_a.pth") + ",heads=2,tap=block=5", "tap block 5");
  expect("dinov2:custom:" + Vit("vit_a.pth") + ",heads=2,rein=" + Vit("vit_b.pth"),
         "no Rein tensors");
  expect("dinov2:vitl14:/no/such/file.pth", "cannot open");
  expect("dinov2:vitq14:" + Vit("vit_a.pth"), "unknown DINOv2 model");
}

}  // namespace
}  // namespace flowclas::encoders
