// model_io/checkpoint.h: a model from one of our checkpoints (the model, its architecture and the
// encoder it was trained with), apart from any training code.
#include "model_io/checkpoint.h"

#include <gtest/gtest.h>

#include <string>

#include "model_io/architecture.h"
#include "tests/gradcheck.h"
#include "tests/temp_path.h"

namespace flowclas::model_io {
namespace {

using ::flowclas::testing::RandomNormal;

FlowClasModelOptions Tiny() {
  FlowClasModelOptions o;
  o.flow.channels = 4;
  o.flow.blocks = 2;
  o.flow.seed = 3;
  o.projection_channels = 0;
  o.num_classes = 0;
  return o;
}

// What flowclas_train writes for the model part of a checkpoint.
std::string SaveTiny(const FlowClasModel<float>& model, const std::string& encoder) {
  Archive a;
  Archive m;
  model.Save(&m);
  a.Merge("model", m);
  a.PutString("config.model", ArchitectureJson(model.options()).dump());
  if (!encoder.empty()) RecordEncoder(encoder, &a);
  const std::string path = ::flowclas::testing::UniqueTempPath("tiny_" + encoder + ".bin");
  a.Save(path);
  return path;
}

TEST(LoadModel, RebuildsTheArchitectureAndTheWeightsInEvaluationMode) {
  FlowClasModel<float> trained(Tiny());
  trained.InitializeFromData(Cast<float>(RandomNormal(Shape{2, 4, 3, 5}, 1)));
  const LoadedModel loaded = LoadModel(SaveTiny(trained, "builtin"));
  EXPECT_FALSE(loaded.official);
  EXPECT_EQ(loaded.encoder, "builtin");
  EXPECT_EQ(ArchitectureJson(loaded.model->options()), ArchitectureJson(Tiny()));
  const Tensor<float> x = Cast<float>(RandomNormal(Shape{1, 4, 3, 5}, 2));
  trained.set_training(false);
  // The same weights, the same code: the same bits.
  const Tensor<float> a = trained.LogLikelihood(x), b = loaded.model->LogLikelihood(x);
  for (int64_t i = 0; i < a.numel(); ++i) ASSERT_EQ(a[i], b[i]) << i;
}

TEST(LoadModel, ACheckpointWithoutAnEncoderSaysSoWithAnEmptySpec) {
  FlowClasModel<float> trained(Tiny());
  trained.InitializeFromData(Cast<float>(RandomNormal(Shape{2, 4, 3, 5}, 1)));
  EXPECT_EQ(LoadModel(SaveTiny(trained, "")).encoder, "");
}

TEST(LoadModel, AFlowSpecIsRecordedAndRebuildsThatFlow) {
  // The official flow writes no spec: its architecture is what every older checkpoint holds.
  EXPECT_FALSE(ArchitectureJson(Tiny()).contains("flow"));
  FlowClasModelOptions o = Tiny();
  o.flow.spec = "actnorm, 2x[permute, affine_coupling(subnet=simple, clamp=1.5)]";
  FlowClasModel<float> trained(o);
  trained.InitializeFromData(Cast<float>(RandomNormal(Shape{2, 4, 3, 5}, 1)));
  ::flowclas::testing::PerturbParameters(trained.Parameters(), 4, 0.1);
  const LoadedModel loaded = LoadModel(SaveTiny(trained, "builtin"));
  EXPECT_EQ(loaded.model->options().flow.spec, o.flow.spec);
  EXPECT_EQ(loaded.model->flow().spec_text(), trained.flow().spec_text());
  const Tensor<float> x = Cast<float>(RandomNormal(Shape{1, 4, 3, 5}, 2));
  trained.set_training(false);
  const Tensor<float> a = trained.LogLikelihood(x), b = loaded.model->LogLikelihood(x);
  for (int64_t i = 0; i < a.numel(); ++i) ASSERT_EQ(a[i], b[i]) << i;
  // A spec the registry cannot read is an error naming the checkpoint's entry.
  nlohmann::json bad = ArchitectureJson(o);
  bad["flow"] = "2x[actnorm, permte]";
  try {
    ArchitectureFromJson(bad, "ck.bin: config.model");
    ADD_FAILURE() << "expected an error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("permte"), std::string::npos) << e.what();
  }
}

TEST(LoadModel, AMissingFileIsAnErrorNamingIt) {
  const std::string path = ::flowclas::testing::UniqueTempPath("absent.bin");
  try {
    LoadModel(path);
    FAIL() << "no error";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace flowclas::model_io
