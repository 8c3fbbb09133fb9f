// The run configuration's JSON: a round trip keeps every setting; reading is strict (missing,
// unknown, mistyped keys and enum names outside their tables are errors naming the key path and
// the valid names) and validates (every numeric setting's range, the rules between settings);
// one setting set by key path is read as JSON is; resuming may change only the mutable settings;
// checkpoints keep their architecture record.
#include "train/run_config.h"
#include "model_io/architecture.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <limits>
#include <string>
#include <vector>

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
  c.trainer.model.flow.channels = 34;
  c.trainer.model.num_classes = 7;
  c.trainer.model.projection_channels = 0;  // the mode's heads: segmentation only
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
  j["model"]["seed"] = -1;
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: model.seed: integer out of range: -1");
  j = good;
  j["run"] = 4;
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: run: expected a JSON object, got number");
}

TEST(RunConfig, ReadingValidatesNamingTheFileAndTheKeyPath) {
  nlohmann::json j = ToJson(NonDefaultConfig());
  j["model"]["blocks"] = -1;  // a signed field, so the type is right; the range is not
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "runs/a/config.json"); }),
            "runs/a/config.json: model.blocks: must be >= 1, got -1");
  j = ToJson(NonDefaultConfig());
  j["objective"]["tau"] = 0;
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: objective.tau: must be > 0, got 0");
  j["objective"]["tau"] = 0.1;
  j["model"]["clamp"] = 0.0;
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { RunConfigFromJson(j, "c"); }),
            "c: model.clamp: must be > 0, got 0");
}

// A config whose every setting is in range, with no rule broken, and resolved.
RunConfig ValidConfig() {
  RunConfig c = NonDefaultConfig();
  Validate(c);
  return c;
}

TEST(RunConfig, EveryNumericSettingHasItsRange) {
  // NaN is out of every floating-point range, -1 out of every signed integer one (counts, sizes,
  // steps, intervals: each >= 0 or >= 1) and of every floating-point one too. Each is refused
  // naming its own key path. The unsigned seeds take every value.
  int nan_taken = 0, minus_one_taken = 0;
  for (const std::string& path : SettingPaths()) {
    for (const nlohmann::json& bad :
         {nlohmann::json(std::numeric_limits<double>::quiet_NaN()), nlohmann::json(-1)}) {
      RunConfig c = ValidConfig();
      try {
        SetSetting(&c, path, bad, "test");
      } catch (const ConfigError&) {
        continue;  // not a field of this type
      }
      (bad.is_number_float() ? nan_taken : minus_one_taken) += 1;
      try {
        Validate(c);
        ADD_FAILURE() << path << " = " << bad.dump() << " passed";
      } catch (const InvalidSetting& e) {
        EXPECT_EQ(e.path(), path) << e.what();
      }
    }
  }
  // The floating-point settings: 5 of the copy-paste, the clamp, 5 of the objective and 9 of the
  // optimisation; with them, -1 reaches the 17 signed integers.
  EXPECT_EQ(nan_taken, 20);
  EXPECT_EQ(minus_one_taken, 20 + 17);
  // A scale factor list is numeric too: each must be positive.
  RunConfig c = ValidConfig();
  c.data.loader.mix.scale_factors = {0.5, 0};
  EXPECT_EQ(testing::ErrorOf<InvalidSetting>([&] { Validate(c); }),
            "data.loader.mix.scale_factors: must all be > 0, got 0");
}

TEST(RunConfig, RulesBetweenSettingsNameTheSettingAtFault) {
  const auto error = [](const std::function<void(RunConfig&)>& change,
                        const ValidateOptions& options = {}) {
    RunConfig c = ValidConfig();
    change(c);
    return testing::ErrorOf<InvalidSetting>([&] { Validate(c, options); });
  };
  EXPECT_EQ(error([](RunConfig&) {}, {.ranks = 2}),
            "data.loader.batch_size: must be divisible by the 2 ranks that share it, got 3");
  EXPECT_EQ(error([](RunConfig& c) { c.data.loader.batch_size = 4; }, {.ranks = 2}), "(no error)");
  EXPECT_EQ(error([](RunConfig& c) { c.data.loader.mix.max_scale = 0.05; }),
            "data.loader.mix.max_scale: must be >= data.loader.mix.min_scale (0.1), got 0.05");
  EXPECT_EQ(error([](RunConfig& c) { c.data.loader.mix.scale_factors.clear(); }),
            "data.loader.mix.scale_factors: must hold a factor to draw from (or set "
            "data.loader.mix.continuous_scale), got none");
  EXPECT_EQ(error([](RunConfig& c) {
              c.data.loader.mix.scale_factors.clear();
              c.data.loader.mix.continuous_scale = true;
            }),
            "(no error)");
  EXPECT_EQ(error([](RunConfig& c) { c.trainer.schedule.total_steps = 1; }),
            "optimisation.total_steps: must be >= 2, got 1");
  EXPECT_EQ(
      error([](RunConfig& c) { c.trainer.head_warmup_steps = 321; }),
      "optimisation.head_warmup_steps: must be below optimisation.total_steps (321), got 321");
  EXPECT_EQ(error([](RunConfig& c) {
              c.trainer.mode = ObjectiveMode::kBaseline;
              c.trainer.model.num_classes = 0;
            }),
            "optimisation.head_warmup_steps: mode baseline trains no head, so it has no heads' "
            "warm-up; got 40");
  EXPECT_EQ(error([](RunConfig& c) { c.trainer.segmentation_fade_start = 320; }),
            "optimisation.segmentation_fade_start: must be below the last step, "
            "optimisation.total_steps - 1 (320), got 320");
  EXPECT_EQ(error([](RunConfig& c) {
              c.trainer.mode = ObjectiveMode::kOutlierMinOE;
              c.trainer.model.num_classes = 0;
              c.trainer.head_warmup_steps = 0;
            }),
            "optimisation.segmentation_fade_start: mode outlier_min_oe has no segmentation terms "
            "to fade; got 200");
  EXPECT_EQ(error([](RunConfig& c) { c.trainer.model.projection_channels = 8; }),
            "model.projection_channels: mode k_plus_1_seg_oe trains no projection head, the model "
            "has one (got 8; ModelForMode builds the heads a mode needs)");
  EXPECT_EQ(error([](RunConfig& c) { c.trainer.model.num_classes = 0; }),
            "model.num_classes: mode k_plus_1_seg_oe needs a segmentation head, the model has none "
            "(got 0; ModelForMode builds the heads a mode needs)");
  EXPECT_EQ(
      error([](RunConfig& c) { c.trainer.mode = ObjectiveMode::kBinarySegOE; }),
      "model.num_classes: mode binary_seg_oe segments inliers from outliers: must be 2, got 7");
}

TEST(RunConfig, BeforeResolutionTheHeadsAndAZeroStepCountWait) {
  // As the flags give it: the official heads (both) whatever the mode, and the step count 0 for
  // "from the epochs"; ResolveRunConfig sets both.
  RunConfig c = ValidConfig();
  c.trainer.model.projection_channels = 128;
  c.trainer.schedule.total_steps = 0;
  EXPECT_EQ(testing::ErrorOf<InvalidSetting>([&] { Validate(c, {.resolved = false}); }),
            "(no error)");
  EXPECT_NE(testing::ErrorOf<InvalidSetting>([&] { Validate(c); }), "(no error)");
  c.trainer.schedule.total_steps = 1;  // given, so checked
  EXPECT_EQ(testing::ErrorOf<InvalidSetting>([&] { Validate(c, {.resolved = false}); }),
            "optimisation.total_steps: must be >= 2, got 1");
}

TEST(RunConfig, OneSettingIsSetByKeyPathAsJsonReadsIt) {
  RunConfig c = NonDefaultConfig();
  SetSetting(&c, "model.blocks", 3, "test");
  SetSetting(&c, "objective.mode", "cl_only", "test");
  SetSetting(&c, "optimisation.head_lr_scale", 2.5, "test");  // left out of ToJson at 1
  SetSetting(&c, "data.loader.mix.scale_factors", {0.25, 0.5}, "test");
  EXPECT_EQ(c.trainer.model.flow.blocks, 3);
  EXPECT_EQ(c.trainer.mode, ObjectiveMode::kCLOnly);
  EXPECT_EQ(c.trainer.head_lr_scale, 2.5);
  EXPECT_EQ(c.data.loader.mix.scale_factors, (std::vector<double>{0.25, 0.5}));
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { SetSetting(&c, "model.blocks", "8", "--blocks"); }),
            "--blocks: model.blocks: expected an integer, got \"8\"");
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { SetSetting(&c, "model.clamp_kind", "x", "s"); }),
            "s: model.clamp_kind: unknown value 'x' (valid: tanh, tanh_scaled)");
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { SetSetting(&c, "model.depth", 8, "s"); }),
            "s: model.depth: no such setting");
  EXPECT_EQ(testing::ErrorOf<ConfigError>([&] { SetSetting(&c, "model", 8, "s"); }),
            "s: model: no such setting");
  // Every path of the JSON, and those left out at their old value.
  const std::vector<std::string> paths = SettingPaths();
  for (const char* p : {"preset", "data.loader.mix.height", "model.input_norm", "objective.nll",
                        "optimisation.segmentation_fade_start", "run.diagnose_every"})
    EXPECT_NE(std::find(paths.begin(), paths.end(), p), paths.end()) << p;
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

TEST(RunConfig, TheMutableSettingsAreThoseOfTheFlagsResumeMayChange) {
  EXPECT_EQ(MutableOnResume(),
            (std::vector<std::string>{"data.loader.threads", "optimisation.total_steps",
                                      "run.checkpoint_every", "run.log_every", "run.diagnose_every",
                                      "run.threads"}));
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
