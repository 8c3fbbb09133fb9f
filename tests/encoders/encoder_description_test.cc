#include "encoders/encoder_description.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "encoders/encoder.h"
#include "encoders/encoder_factory.h"

namespace flowclas::encoders {
namespace {

TEST(EncoderDescription, CommittedDescriptionsParseWithTheDocumentedTaps) {
  const std::vector<std::string> names = CommittedEncoderNames();
  ASSERT_EQ(names.size(), 4u);
  const EncoderDescription e =
      LoadEncoderDescription(EncoderDescriptionDir() + "/espnetv2_s2.0_cityscapes.json");
  EXPECT_EQ(e.taps.at("feat_s8").channels, 256);
  EXPECT_EQ(e.taps.at("feat_s16").stride, 16);
  EXPECT_FALSE(e.bgr);
  const EncoderDescription p =
      LoadEncoderDescription(EncoderDescriptionDir() + "/espnet_p2q8_cityscapes.json");
  EXPECT_TRUE(p.bgr);
  EXPECT_EQ(p.taps.at("feat_s4").channels, 131);
  // (x - 72.39) / 45.32 / 255 == (x * scale - mean) / std
  EXPECT_NEAR((100 * p.scale - p.mean[0]) / p.std[0], (100 - 72.39) / 45.32 / 255, 1e-9);
  const EncoderDescription m =
      LoadEncoderDescription(EncoderDescriptionDir() + "/mobilenet_v1_0.75_imagenet.json");
  EXPECT_EQ(m.taps.at("conv_pw_5_relu").channels, 192);
  EXPECT_NEAR((255 * m.scale - m.mean[0]) / m.std[0], 1.0, 1e-9);
  EXPECT_NEAR((0 * m.scale - m.mean[0]) / m.std[0], -1.0, 1e-9);
}

TEST(EncoderDescription, InvalidDescriptionsNameTheFile) {
  const std::string ok =
      R"({"name": "n", "model": "m.onnx", "taps": {"t": {"channels": 4, "stride": 8}}})";
  EXPECT_NO_THROW(ParseEncoderDescription(ok, "x.json"));
  for (
      const std::string& bad :
      {std::string("{"), std::string(R"({"model": "m.onnx", "taps": {}})"),
       std::string(R"({"name": "n", "model": "m", "taps": {}})"),
       std::string(
           R"({"name": "n", "model": "m", "channel_order": "rbg", "taps": {"t": {"channels": 4, "stride": 8}}})"),
       std::string(
           R"({"name": "n", "model": "m", "input_multiple": 12, "taps": {"t": {"channels": 4, "stride": 8}}})"),
       std::string(
           R"({"name": "n", "model": "m", "default_tap": "u", "taps": {"t": {"channels": 4, "stride": 8}}})"),
       std::string(
           R"({"name": "n", "model": "m", "std": [1, 0, 1], "taps": {"t": {"channels": 4, "stride": 8}}})")}) {
    try {
      ParseEncoderDescription(bad, "bad.json");
      FAIL() << bad;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
    }
  }
}

// Fuzz finding of tests/fuzz/encoder_description_fuzz.cc (regression input in
// tests/fuzz/corpus/encoder_description/): a float stride of 4e48 was cast to int (UBSan).
TEST(EncoderDescription, IntegerFieldsMustBeIntegersThatFit) {
  for (const std::string& field :
       {std::string(R"("stride": 4e48)"), std::string(R"("stride": 8.5)"),
        std::string(R"("stride": 9223372036854775808)"), std::string(R"("stride": "8")")}) {
    const std::string text =
        R"({"name": "n", "model": "m", "taps": {"t": {"channels": 4, )" + field + "}}}";
    try {
      ParseEncoderDescription(text, "bad.json");
      FAIL() << text;
    } catch (const std::runtime_error& e) {
      EXPECT_NE(std::string(e.what()).find("bad.json"), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("stride"), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ParseEncoderDescription(
                   R"({"name": "n", "model": "m", "input_multiple": 1e20,
                       "taps": {"t": {"channels": 4, "stride": 8}}})",
                   "bad.json"),
               std::runtime_error);
}

TEST(EncoderDescription, MissingModelListsWhereItLooked) {
  EncoderDescription d = ParseEncoderDescription(
      R"({"name": "n", "model": "no_such_model.onnx", "taps": {"t": {"channels": 4, "stride": 8}}})",
      "/tmp/desc.json");
  try {
    ResolveModelPath(d, "/tmp/models");
    FAIL();
  } catch (const std::runtime_error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("no_such_model.onnx"), std::string::npos);
    EXPECT_NE(m.find("/tmp/models"), std::string::npos) << m;
  }
  EXPECT_THROW(OpenEncoder("no_such_encoder"), std::runtime_error);
  EXPECT_THROW(OpenEncoder("builtin,tap=x"), std::runtime_error);
}

TEST(EncoderPadding, PadsSymmetricallyToTheMultiple) {
  const Padding p = PaddingToMultiple({1024, 512}, 14);  // -> 1036 x 518
  EXPECT_EQ(p.left, 6);
  EXPECT_EQ(p.right, 6);
  EXPECT_EQ(p.top, 3);
  EXPECT_EQ(p.bottom, 3);
  EXPECT_EQ(PaddedSize({1024, 512}, 14), cv::Size(1036, 518));
  const Padding q = PaddingToMultiple({33, 32}, 32);
  EXPECT_EQ(q.left + q.right, 31);
  EXPECT_EQ(q.left, 15);
  const cv::Mat y = PadLabels(cv::Mat(32, 33, CV_8UC1, cv::Scalar(3)), q);
  EXPECT_EQ(y.size(), cv::Size(64, 32));
  EXPECT_EQ(y.at<uint8_t>(0, 0), 255);
  EXPECT_EQ(y.at<uint8_t>(0, 15), 3);
  EXPECT_EQ(q.ContentRect({33, 32}), cv::Rect(15, 0, 33, 32));
}

// An installed library finds the descriptions where $FLOWCLAS_ENCODER_DIR says (after
// cmake --install --prefix to another place than the configured one).
TEST(EncoderDescription, TheDescriptionFolderCanBeGivenAtRunTime) {
  const std::string built_in = EncoderDescriptionDir();
  setenv("FLOWCLAS_ENCODER_DIR", "/opt/somewhere/share/flowclas/encoders", 1);
  EXPECT_EQ(EncoderDescriptionDir(), "/opt/somewhere/share/flowclas/encoders");
  unsetenv("FLOWCLAS_ENCODER_DIR");
  EXPECT_EQ(EncoderDescriptionDir(), built_in);
}

}  // namespace
}  // namespace flowclas::encoders
