#include "encoders/builtin_encoder.h"

#include <gtest/gtest.h>

#include <cmath>

#include "data/synthetic_scene.h"
#include "encoders/encoder_factory.h"

namespace flowclas::encoders {

using namespace ::flowclas::data;  // the synthetic scenes and readers the encoders are tried on
namespace {

SyntheticSceneOptions Size(int h, int w) {
  SyntheticSceneOptions o;
  o.height = h;
  o.width = w;
  return o;
}

TEST(BuiltinEncoder, ShapesStrideAndPadding) {
  BuiltinEncoder enc;
  const cv::Mat img = GenerateRoadScene(1, Size(100, 190)).image;
  const Tensor<float> f = enc.Encode({img, img});
  EXPECT_EQ(f.shape(), (Shape{2, BuiltinEncoder::kChannels, 13, 24}));  // 104 x 192 padded
  EXPECT_EQ(enc.FeatureSize(img.size()), cv::Size(24, 13));
  for (int64_t i = 0; i < f.numel(); ++i) ASSERT_TRUE(std::isfinite(f[i]));
  EXPECT_EQ(OpenEncoder("builtin")->channels(), BuiltinEncoder::kChannels);
}

TEST(BuiltinEncoder, DeterministicAndBatchIndependent) {
  BuiltinEncoder enc;
  const cv::Mat a = GenerateRoadScene(2, Size(64, 128)).image;
  const cv::Mat b = GenerateRoadScene(3, Size(64, 128)).image;
  const Tensor<float> ab = enc.Encode({a, b}), bb = enc.Encode({b}), again = enc.Encode({a, b});
  const int64_t per = ab.numel() / 2;
  // Bit equality: each image goes through EncodeOne on its own (the batch only places the maps),
  // so b's features are one computation whether b comes second or alone; OpenCV's Mats
  // (cv::fastMalloc) and our tensors (graph/aligned_buffer.h) are 64-byte aligned, so no SIMD path
  // depends on where the heap put them.
  for (int64_t i = 0; i < per; ++i) ASSERT_EQ(ab[per + i], bb[i]);
  for (int64_t i = 0; i < ab.numel(); ++i) ASSERT_EQ(ab[i], again[i]);
}

TEST(BuiltinEncoder, FeaturesSeparateRoadFromSkyAndStayInRange) {
  BuiltinEncoder enc;
  const Sample s = GenerateRoadScene(4, Size(128, 256));
  const Tensor<float> f = enc.Encode({s.image});
  // Cell (0, 16) is sky, cell (13, 16) road (see labels); colour and texture differ.
  ASSERT_EQ(s.labels.at<uint8_t>(4, 132), 10);
  double dist = 0;
  for (int c = 0; c < BuiltinEncoder::kChannels; ++c) {
    const double d = f.at(0, c, 0, 16) - f.at(0, c, 13, 16);
    dist += d * d;
  }
  EXPECT_GT(std::sqrt(dist), 0.5);
  float lo = 1e9f, hi = -1e9f;
  for (int64_t i = 0; i < f.numel(); ++i) lo = std::min(lo, f[i]), hi = std::max(hi, f[i]);
  EXPECT_GT(lo, -10.f);
  EXPECT_LT(hi, 10.f);
}

TEST(BuiltinEncoder, ShiftByOneCellShiftsTheLocalFeatures) {
  BuiltinEncoder enc;
  const cv::Mat img = GenerateRoadScene(5, Size(64, 128)).image;
  cv::Mat shifted(img.size(), img.type(), cv::Scalar::all(0));
  img(cv::Rect(8, 0, 120, 64)).copyTo(shifted(cv::Rect(0, 0, 120, 64)));
  const Tensor<float> a = enc.Encode({img}), b = enc.Encode({shifted});
  // Cell means (channels 0..5) are exactly shifted in the interior.
  for (int c = 0; c < 6; ++c)
    for (int y = 0; y < 8; ++y)
      for (int x = 1; x < 14; ++x) ASSERT_NEAR(a.at(0, c, y, x + 1), b.at(0, c, y, x), 1e-5);
}

}  // namespace
}  // namespace flowclas::encoders
