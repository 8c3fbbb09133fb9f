// The presets' table: every preset sets valid settings on the official run, each the values it
// always had (the synthetic, cpu and allo runs of before, setting by setting); settings given
// explicitly are left as they are; the cpu preset's heads' warm-up follows the resolved length
// and mode; an unknown name is an error listing the valid ones.
#include "train/presets.h"

#include <gtest/gtest.h>

#include <string>

#include "tests/error_of.h"

namespace flowclas::train {
namespace {

struct Applied {
  RunConfig config = OfficialRunConfig();
  Resolution resolution;
};

Applied With(const std::string& preset, const std::set<std::string>& given = {}) {
  Applied a;
  ApplyPreset(FindPreset(preset), given, &a.config, &a.resolution);
  return a;
}

TEST(Presets, TheOfficialRunIsTheDefaultsWithTheOfficialBatchAndLengthFromEpochs) {
  const RunConfig official = OfficialRunConfig();
  EXPECT_EQ(official.data.loader.batch_size, 16);
  EXPECT_EQ(official.trainer.schedule.total_steps, 0);
  EXPECT_EQ(Resolution{}.epochs, 600);
  RunConfig c = official;
  c.data.loader.batch_size = RunConfig().data.loader.batch_size;
  c.trainer.schedule.total_steps = RunConfig().trainer.schedule.total_steps;
  EXPECT_EQ(ToJson(c), ToJson(RunConfig()));
}

TEST(Presets, EveryPresetSetsValidSettingsAndSaysWhyInOneLine) {
  std::set<std::string> names;
  for (const Preset& p : Presets()) {
    SCOPED_TRACE(p.name);
    EXPECT_TRUE(names.insert(p.name).second);
    EXPECT_FALSE(p.why.empty());
    EXPECT_EQ(p.why.find('\n'), std::string::npos);
    const Applied a = With(p.name);
    EXPECT_EQ(a.config.preset, p.name);
    EXPECT_NO_THROW(Validate(a.config, {.resolved = false}));
  }
  EXPECT_EQ(names, (std::set<std::string>{"synthetic", "cityscapes", "cpu", "allo", "custom"}));
  EXPECT_EQ(ToJson(With("cityscapes").config), ToJson([] {
              RunConfig c = OfficialRunConfig();
              c.preset = "cityscapes";
              return c;
            }()));
}

TEST(Presets, EachSetsItsValues) {
  const RunConfig synthetic = With("synthetic").config;
  EXPECT_EQ(synthetic.trainer.model.input_norm, InputNorm::kNone);
  EXPECT_EQ(synthetic.trainer.objective.alpha, 2e-5);
  EXPECT_EQ(synthetic.trainer.model.flow.blocks, 8);
  EXPECT_EQ(synthetic.data.loader.mix.height, 256);
  EXPECT_EQ(synthetic.data.loader.mix.width, 512);
  EXPECT_EQ(synthetic.data.loader.batch_size, 4);
  EXPECT_EQ(synthetic.trainer.schedule.total_steps, 300);
  EXPECT_EQ(synthetic.trainer.schedule.max_lr, 1e-3);
  EXPECT_EQ(synthetic.trainer.objective.contrastive.tau, 0.1);
  EXPECT_EQ(synthetic.checkpoint_every, 100);

  const RunConfig cpu = With("cpu").config;
  EXPECT_EQ(cpu.data.encoder, "espnetv2_s2.0_cityscapes");
  EXPECT_EQ(cpu.trainer.model.input_norm, InputNorm::kLayerNorm);
  EXPECT_EQ(cpu.trainer.objective.alpha, 2e-5);
  EXPECT_EQ(cpu.trainer.model.flow.blocks, 8);
  EXPECT_EQ(cpu.data.loader.mix.height, 256);
  EXPECT_EQ(cpu.data.loader.mix.width, 512);
  EXPECT_EQ(cpu.data.loader.batch_size, 4);
  EXPECT_EQ(cpu.trainer.schedule.total_steps, 200);
  EXPECT_EQ(cpu.trainer.schedule.max_lr, 1e-4);
  EXPECT_EQ(cpu.trainer.head_lr_scale, 10);
  EXPECT_EQ(cpu.checkpoint_every, 50);
  EXPECT_EQ(cpu.trainer.head_warmup_steps, 0);  // set once the length is known

  const Applied allo = With("allo");
  EXPECT_EQ(allo.config.trainer.schedule.max_lr, 1e-5);
  EXPECT_EQ(allo.config.trainer.objective.contrastive.tau, 0.10);
  EXPECT_EQ(allo.config.data.loader.batch_size, 64);
  EXPECT_EQ(allo.config.trainer.schedule.total_steps, 0);
  EXPECT_EQ(allo.resolution.epochs, 50);
  EXPECT_EQ(allo.config.trainer.mode, ObjectiveMode::kCLOnly);
  // The whole of ALLO's copy-paste.
  EXPECT_EQ(ToJson(allo.config)["data"]["loader"]["mix"], ToJson([] {
              RunConfig c;
              c.data.loader.mix = data::CopyPasteOptions::Allo();
              return c;
            }())["data"]["loader"]["mix"]);
}

TEST(Presets, GivenSettingsWin) {
  Applied a = With("synthetic", {"model.blocks", "data.loader.mix.height"});
  EXPECT_EQ(a.config.trainer.model.flow.blocks, 16);
  EXPECT_EQ(a.config.data.loader.mix.height, 512);
  EXPECT_EQ(a.config.data.loader.mix.width, 512);
  a = With("allo", {"resolution.epochs"});
  EXPECT_EQ(a.resolution.epochs, 600);
  // What ApplyPreset reports is what it set.
  RunConfig c = OfficialRunConfig();
  Resolution r;
  const std::vector<Setting> set =
      ApplyPreset(FindPreset("allo"), {"objective.tau", "objective.mode"}, &c, &r);
  ASSERT_EQ(set.size(), FindPreset("allo").settings.size() - 2);
  for (const Setting& s : set) EXPECT_NE(s.path.rfind("objective.", 0), 0u) << s.path;
}

TEST(Presets, CpuHeadWarmupIsFiftyStepsOrAQuarterOfAShorterRunAndNoneWithoutHeads) {
  const auto warmup = [](int64_t steps, ObjectiveMode mode, const std::set<std::string>& given) {
    RunConfig c = With("cpu").config;
    c.trainer.schedule.total_steps = steps;
    c.trainer.mode = mode;
    c.trainer.head_warmup_steps = 7;  // as given
    const std::vector<Setting> set = ApplyResolvedPreset(FindPreset("cpu"), given, &c);
    EXPECT_EQ(set.empty(), c.trainer.head_warmup_steps == 7);
    return c.trainer.head_warmup_steps;
  };
  EXPECT_EQ(warmup(200, ObjectiveMode::kFull, {}), 50);
  EXPECT_EQ(warmup(600, ObjectiveMode::kFull, {}), 50);
  EXPECT_EQ(warmup(100, ObjectiveMode::kFull, {}), 25);
  EXPECT_EQ(warmup(4, ObjectiveMode::kCLOnly, {}), 1);
  EXPECT_EQ(warmup(200, ObjectiveMode::kBaseline, {}), 7);
  EXPECT_EQ(warmup(200, ObjectiveMode::kFull, {"optimisation.head_warmup_steps"}), 7);
  RunConfig synthetic = With("synthetic").config;
  EXPECT_TRUE(ApplyResolvedPreset(FindPreset("synthetic"), {}, &synthetic).empty());
}

TEST(Presets, UnknownNameListsTheValidOnes) {
  EXPECT_EQ(testing::ErrorOf<ConfigError>([] { FindPreset("imagenet"); }),
            "unknown preset 'imagenet' (valid: synthetic, cityscapes, cpu, allo, custom)");
}

}  // namespace
}  // namespace flowclas::train
