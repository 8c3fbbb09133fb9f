// OpenEncoder's spec grammar, the same for every kind: options before or after the path, and an
// unknown option named with the ones the kind takes.
#include "encoders/encoder_factory.h"

#include <gtest/gtest.h>

#include <string>

#include "encoders/dinov2_encoder.h"
#include "tests/test_data.h"

namespace flowclas::encoders {
namespace {

std::string Vit(const std::string& name) { return testing::FixtureDir() + "/vit/" + name; }

// The message of what OpenEncoder(spec) throws ("" when it opens).
std::string ErrorOf(const std::string& spec) {
  try {
    OpenEncoder(spec);
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}

#define EXPECT_ERROR_HAS(spec, part) \
  EXPECT_NE(ErrorOf(spec).find(part), std::string::npos) << ErrorOf(spec)

TEST(EncoderFactory, BuiltinTakesNoOptionsAndNoPath) {
  EXPECT_EQ(OpenEncoder("builtin")->stride(), 8);
  EXPECT_ERROR_HAS("builtin,tap=x",
                   "spec \"builtin,tap=x\": unknown option \"tap\" (builtin "
                   "takes no options)");
  EXPECT_ERROR_HAS("builtin:x", "builtin takes no path");
}

TEST(EncoderFactory, DescriptionKindsNameTheirOptions) {
  EXPECT_ERROR_HAS("espnetv2_s2.0_cityscapes,colour=1",
                   "unknown option \"colour\" (espnetv2_s2.0_cityscapes takes model_dir, tap)");
  EXPECT_ERROR_HAS("onnx,colour=1:/nonexistent/d.json",
                   "unknown option \"colour\" (onnx takes model_dir, tap)");
  EXPECT_ERROR_HAS("onnx", "onnx needs its description");
  EXPECT_ERROR_HAS("espnetv2_s2.0_cityscapes:x.json", "takes no path");
  EXPECT_ERROR_HAS("no_such_encoder", "unknown encoder (builtin, onnx:FILE.json");
  // Options after the path end it: the description file is d.json.
  const std::string e = ErrorOf("onnx:/nonexistent/d.json,tap=feat_s16");
  EXPECT_NE(e.find("/nonexistent/d.json"), std::string::npos) << e;
  EXPECT_EQ(e.find("d.json,tap"), std::string::npos) << e;
}

TEST(EncoderFactory, Dinov2OptionsBeforeAndAfterThePath) {
  auto before = OpenEncoder("dinov2,heads=2,tap=block=0:custom:" + Vit("vit_a.pth"));
  auto after = OpenEncoder("dinov2:custom:" + Vit("vit_a.pth") + ",heads=2,tap=block=0");
  auto both = OpenEncoder("dinov2,heads=2:custom:" + Vit("vit_a.pth") + ",tap=block=0");
  for (const auto* enc : {before.get(), after.get(), both.get()}) {
    EXPECT_EQ(enc->name(), "dinov2:custom:block=0");
    EXPECT_EQ(dynamic_cast<const Dinov2Encoder&>(*enc).tap().block, 0);
  }
  const std::string base = "dinov2:custom:" + Vit("vit_a.pth");
  EXPECT_ERROR_HAS(base + ",heads=2,colour=1",
                   "unknown option \"colour\" (dinov2 takes heads, interpolate, rein, tap)");
  EXPECT_ERROR_HAS("dinov2,heads=2:custom:" + Vit("vit_a.pth") + ",heads=3",
                   "option \"heads\" given twice");
  EXPECT_ERROR_HAS(base + ",heads=2x", "option heads=2x is not an integer");
  EXPECT_ERROR_HAS(base + ",heads", "option \"heads\" is not key=value");
}

}  // namespace
}  // namespace flowclas::encoders
