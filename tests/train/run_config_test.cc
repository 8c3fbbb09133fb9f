// The run configuration's JSON: a round trip keeps every setting; reading is strict (missing,
// unknown, mistyped keys and enum names outside their tables are errors naming the key path and
// the valid names); resuming may change only the mutable settings; checkpoints keep their
// architecture record.
#include "train/run_config.h"
#include "model_io/architecture.h"

#include <gtest/gtest.h>

#include <string>

#include "tests/error_of.h"

namespace flowclas::train {
namespace {

RunConfig NonDefaultConfig() {
  RunConfig c;
  c.preset = "synthetic";
  c.data.inliers = "camvid:/x";
  c.data.loader.batch_size = 3;
  c.data.loader.mix.scale_factors = {0.2, 0.4};
  c.data.loader.mix.height = 128;
  c.trainer.model.flow.blocks = 5;
  c.trainer.model.flow.subnet = SubnetKind::kSimple;
  c.trainer.model.flow.coupling.clamp_kind = SoftClampKind::kTanhScaled;
  c.trainer.model.flow.invertible_backward = true;
  c.trainer.model.num_classes = 7;
  c.trainer.mode = ObjectiveMode::kKPlus1SegOE;
  c.trainer.objective.nll.logdet = NllLogDet::kExactMasked;
  c.trainer.objective.lovasz.normalization = LovaszNormalization::kPresentClasses;
  c.trainer.objective.alpha = 2e-5;
  c.trainer.schedule.total_steps = 321;
  c.trainer.seed = 9;
  c.trainer.head_lr_scale = 10;
  c.trainer.head_warmup_steps = 40;
  c.trainer.segmentation_fade_start = 200;
  c.checkpoint_every = 17;
  c.diagnose_every = 25;
  return c;
}

TEST(RunConfig, JsonRoundTripKeepsEverySetting) {
  const RunConfig c = NonDefaultConfig();
  const nlohmann::json j = ToJson(c);
  const RunConfig back = RunConfigFromJson(j, "test");
  EXPECT_EQ(ToJson(back), j);  // doubles round-trip exactly through nlohmann::json's text
  EXPECT_EQ(back.trainer.model.flow.subnet, SubnetKind::kSimple);
  EXPECT_EQ(back.trainer.mode, ObjectiveMode::kKPlus1SegOE);
  EXPECT_EQ(back.data.loader.mix.scale_factors, (std::vector<double>{0.2, 0.4}));
  EXPECT_EQ(j["model"]["clamp_kind"], "tanh_scaled");
  EXPECT_EQ(j["objective"]["mode"], "k_plus_1_seg_oe");
  EXPECT_EQ(back.trainer.head_lr_scale, 10);
  EXPECT_EQ(back.trainer.head_warmup_steps, 40);
  EXPECT_EQ(back.trainer.segmentation_fade_start, 200);
  EXPECT_TRUE(ChangedOnResume(c, back).empty());
}

TEST(RunConfig, UnknownEnumNameIsAnErrorNamingTheValueAndTheValidOnes) {
  nlohmann::json j = ToJson(NonDefaultConfig());
  j["model"]["clamp_kind"] = "tanh2";
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "runs/a/config.json"); }),
            "runs/a/config.json: model.clamp_kind: unknown value 'tanh2' (valid: tanh, tanh_scaled)");
  j = ToJson(NonDefaultConfig());
  j["objective"]["mode"] = "everything";
  EXPECT_NE(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); })
                .find("c: objective.mode: unknown value 'everything' (valid: full, baseline"),
            std::string::npos);
}

TEST(RunConfig, ReadingIsStrict) {
  const nlohmann::json good = ToJson(NonDefaultConfig());
  nlohmann::json j = good;
  j["data"]["loader"].erase("batch_size");
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: data.loader.batch_size: missing");
  j = good;
  j["model"]["hidden"] = 3;
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: model.hidden: unknown setting (a configuration from another version?)");
  j = good;
  j["model"]["blocks"] = "8";
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: model.blocks: expected an integer, got \"8\"");
  j = good;
  j["model"]["blocks"] = 2.5;
  EXPECT_NE(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }).find("expected an integer"),
            std::string::npos);
  j = good;
  j["model"]["blocks"] = -1;
  EXPECT_NO_THROW(RunConfigFromJson(j, "c"));  // a signed field; ranges are the trainer's to check
  j["model"]["seed"] = -1;
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: model.seed: integer out of range: -1");
  j = good;
  j["run"] = 4;
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: run: expected a JSON object, got number");
}

TEST(RunConfig, SettingsAddedLaterAreLeftOutAtTheirOldValueAndReadBackWhenAbsent) {
  RunConfig c = NonDefaultConfig();
  c.diagnose_every = 0;  // before diagnostics existed, every run had none
  c.trainer.head_lr_scale = 1;  // and every head learnt at the flow's rate
  c.trainer.head_warmup_steps = 0;  // from the first step
  c.trainer.segmentation_fade_start = 0;  // and the segmentation weights held all run
  nlohmann::json j = ToJson(c);
  EXPECT_FALSE(j["optimisation"].contains("segmentation_fade_start"));
  EXPECT_FALSE(j["run"].contains("diagnose_every"));
  EXPECT_FALSE(j["optimisation"].contains("head_lr_scale"));
  EXPECT_FALSE(j["optimisation"].contains("head_warmup_steps"));
  EXPECT_FALSE(j["model"].contains("input_norm"));  // kLayerNorm, the only one before
  RunConfig back = RunConfigFromJson(j, "c");
  EXPECT_EQ(back.diagnose_every, 0);
  EXPECT_EQ(back.trainer.head_lr_scale, 1);
  EXPECT_EQ(back.trainer.head_warmup_steps, 0);
  EXPECT_EQ(back.trainer.segmentation_fade_start, 0);
  EXPECT_EQ(back.trainer.model.input_norm, InputNorm::kLayerNorm);
  c.trainer.model.input_norm = InputNorm::kNone;
  c.diagnose_every = 7;
  j = ToJson(c);
  EXPECT_EQ(j["model"]["input_norm"], "none");
  back = RunConfigFromJson(j, "c");
  EXPECT_EQ(back.trainer.model.input_norm, InputNorm::kNone);
  EXPECT_EQ(back.diagnose_every, 7);
  j["model"]["input_norm"] = "batchnorm";
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: model.input_norm: unknown value 'batchnorm' (valid: layernorm, none)");
}

TEST(RunConfig, ResumeMayChangeOnlyTheMutableSettings) {
  const RunConfig saved = NonDefaultConfig();
  RunConfig resumed = saved;
  resumed.trainer.schedule.total_steps = 1000;
  resumed.threads = 1;
  resumed.data.loader.num_threads = 0;
  resumed.log_every = 1;
  resumed.checkpoint_every = 5;
  resumed.diagnose_every = 0;
  EXPECT_TRUE(ChangedOnResume(saved, resumed).empty());
  resumed.trainer.model.flow.blocks = 6;
  resumed.data.loader.mix.height = 64;
  resumed.trainer.objective.alpha = 1e-6;
  EXPECT_EQ(ChangedOnResume(saved, resumed),
            (std::vector<std::string>{"data.loader.mix.height", "model.blocks", "objective.alpha"}));
}

TEST(RunConfig, ArchitectureRecordIsTheCheckpointsFormat) {
  FlowClasModelOptions m;
  m.flow.channels = 34;
  m.flow.blocks = 8;
  m.num_classes = 19;
  const nlohmann::json j = model_io::ArchitectureJson(m);
  // The keys (and with them the bytes) every checkpoint so far has recorded.
  EXPECT_EQ(j.dump(),
            "{\"blocks\":8,\"channels\":34,\"clamp\":2.0,\"clamp_kind\":\"tanh\",\"num_classes\":19,"
            "\"projection_channels\":128,\"seed\":0,\"subnet\":\"residual\"}");
  EXPECT_EQ(model_io::ArchitectureJson(model_io::ArchitectureFromJson(j, "c")), j);
  nlohmann::json bad = j;
  bad["clamp_kind"] = "soft";
  EXPECT_EQ(testing::ErrorOf<ConfigError>(
                [&] { model_io::ArchitectureFromJson(bad, "ckpt: config.model"); }),
            "ckpt: config.model: clamp_kind: unknown value 'soft' (valid: tanh, tanh_scaled)");
}

}  // namespace
}  // namespace flowclas::train
