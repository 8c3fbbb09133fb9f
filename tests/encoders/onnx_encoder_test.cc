#include "encoders/onnx_encoder.h"

#include <gtest/gtest.h>

#include "data/synthetic_scene.h"
#include "encoders/encoder_factory.h"
#include "tests/test_data.h"

namespace flowclas::encoders {

using namespace ::flowclas::data;  // the synthetic scenes and readers the encoders are tried on
namespace {

cv::Mat Scene(int h, int w, uint64_t seed) {
  SyntheticSceneOptions o;
  o.height = h;
  o.width = w;
  return GenerateRoadScene(seed, o).image;
}

struct Case {
  const char* spec;
  int channels, stride;
};

// Shapes from ../shared/data/README.md at a 256 x 128 input (half of the documented 512 x 256).
TEST(OnnxEncoder, RealEncodersHaveTheDocumentedShapesAndAreDeterministic) {
  REQUIRE_SHARED_DATA(dir, "encoders");
  const cv::Mat a = Scene(128, 256, 1), b = Scene(128, 256, 2);
  for (const Case& c :
       {Case{"espnetv2_s2.0_cityscapes", 256, 8},
        Case{"espnetv2_s2.0_cityscapes,tap=feat_s16", 512, 16},
        Case{"espnet_p2q8_cityscapes", 256, 8}, Case{"mobilenet_v1_1.0_imagenet_preact", 256, 8},
        Case{"mobilenet_v1_0.75_imagenet,tap=conv_pw_3_relu", 96, 4}}) {
    auto enc = OpenEncoder(c.spec);
    EXPECT_EQ(enc->channels(), c.channels) << c.spec;
    EXPECT_EQ(enc->stride(), c.stride) << c.spec;
    const Tensor<float> f = enc->Encode({a, b});
    EXPECT_EQ(f.shape(), (Shape{2, c.channels, 128 / c.stride, 256 / c.stride})) << c.spec;
    const Tensor<float> g = enc->Encode({b});
    const int64_t per = f.numel() / 2;
    double max_diff = 0, norm = 0;
    for (int64_t i = 0; i < per; ++i) {
      max_diff = std::max(max_diff, double(std::abs(f[per + i] - g[i])));
      norm = std::max(norm, double(std::abs(g[i])));
    }
    EXPECT_LE(max_diff, 1e-4 * (1 + norm)) << c.spec << ": batch position changed the features";
    EXPECT_GT(norm, 0) << c.spec;
    const Tensor<float> again = enc->Encode({b});
    for (int64_t i = 0; i < again.numel(); ++i) ASSERT_EQ(again[i], g[i]) << c.spec;
  }
}

TEST(OnnxEncoder, PadsOddSizesUpToTheMultiple) {
  REQUIRE_SHARED_DATA(dir, "encoders");
  auto enc = OpenEncoder("mobilenet_v1_0.75_imagenet");
  const Tensor<float> f = enc->Encode({Scene(100, 250, 3)});  // -> 128 x 256
  EXPECT_EQ(f.shape(), (Shape{1, 192, 16, 32}));
}

TEST(OnnxEncoder, UnknownTapIsAClearError) {
  REQUIRE_SHARED_DATA(dir, "encoders");
  try {
    OpenEncoder("espnetv2_s2.0_cityscapes,tap=feat_s32");
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("feat_s32"), std::string::npos) << e.what();
  }
  // A tap described but absent from the graph, and a described shape the graph does not have.
  EncoderDescription d =
      LoadEncoderDescription(EncoderDescriptionDir() + "/espnetv2_s2.0_cityscapes.json");
  d.taps["not_in_graph"] = EncoderTap{8, 8};
  OnnxEncoderOptions o;
  o.tap = "not_in_graph";
  EXPECT_THROW(OnnxEncoder(d, o), std::runtime_error);
  d.taps["feat_s8"].channels = 255;
  OnnxEncoder wrong(d);
  try {
    wrong.Encode({Scene(64, 64, 1)});
    FAIL();
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("expected 1x255x8x8"), std::string::npos) << e.what();
  }
}

TEST(OnnxEncoder, BlobFollowsTheDescribedPreprocessing) {
  REQUIRE_SHARED_DATA(dir, "encoders");
  const EncoderDescription d =
      LoadEncoderDescription(EncoderDescriptionDir() + "/espnet_p2q8_cityscapes.json");
  OnnxEncoder enc(d);
  cv::Mat img(32, 32, CV_8UC3, cv::Scalar(10, 120, 250));  // R, G, B
  const cv::Mat blob = enc.MakeBlob({img});
  const float* p = blob.ptr<float>();
  // BGR planes: plane 0 is blue.
  EXPECT_NEAR(p[0], (250 - 72.39) / 45.32 / 255, 1e-6);
  EXPECT_NEAR(p[32 * 32 * 2], (10 - 73.16) / 44.91 / 255, 1e-6);
}

TEST(OnnxEncoder, TokensReshapeToTheGrid) {
  // 1 x (1 + 2*3) x 2 tokens: a class token, then a 2 x 3 grid, channel-last.
  const int sizes[3] = {1, 7, 2};
  cv::Mat blob(3, sizes, CV_32F);
  for (int t = 0; t < 7; ++t)
    for (int c = 0; c < 2; ++c) blob.ptr<float>()[t * 2 + c] = static_cast<float>(10 * t + c);
  const Tensor<float> g = TokensToGrid(blob, 1, 2, 3, "vit");
  EXPECT_EQ(g.shape(), (Shape{1, 2, 2, 3}));
  EXPECT_EQ(g.at(0, 0, 0, 0), 10.f);  // token 1 (a reshape copies the values)
  EXPECT_EQ(g.at(0, 1, 1, 2), 61.f);  // token 6, channel 1
  EXPECT_THROW(TokensToGrid(blob, 0, 2, 3, "vit"), std::runtime_error);
}

}  // namespace
}  // namespace flowclas::encoders
