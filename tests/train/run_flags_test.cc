// The flags' table: every key path names a setting of a RunConfig or an input of its resolution,
// none is set by two flags, the invocation's flags set nothing, the topics come in groups, and
// SetRunSetting reaches both.
#include "train/run_flags.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <string>

#include "tests/error_of.h"

namespace flowclas::train {
namespace {

TEST(RunFlags, EveryPathIsASettingOrAResolutionInputAndHasOneFlag) {
  const std::vector<std::string> settings = SettingPaths();
  std::set<std::string> names, paths;
  for (const RunFlag& flag : RunFlags()) {
    SCOPED_TRACE(flag.name);
    EXPECT_TRUE(names.insert(flag.name).second);
    EXPECT_EQ(FindRunFlag(flag.name), &flag);
    if (flag.on_resume == OnResume::kInvocation) {
      EXPECT_TRUE(flag.paths.empty());
    }
    for (const std::string& path : flag.paths) {
      EXPECT_TRUE(std::find(settings.begin(), settings.end(), path) != settings.end() ||
                  path == "resolution.epochs" || path == "resolution.num_classes")
          << path;
      EXPECT_TRUE(paths.insert(path).second) << path << " has two flags";
      EXPECT_EQ(FlagFor(path), &flag);
    }
  }
  EXPECT_EQ(FindRunFlag("nonsense"), nullptr);
  EXPECT_EQ(FlagFor("data.loader.prefetch"), nullptr);
  EXPECT_EQ(FlagFor("optimisation.sampler_seed")->name, "seed");
}

TEST(RunFlags, TopicsComeInGroupsPresetsFirst) {
  std::vector<std::string> topics;
  for (const RunFlag& flag : RunFlags())
    if (topics.empty() || topics.back() != flag.topic) topics.push_back(flag.topic);
  EXPECT_EQ(topics, (std::vector<std::string>{"presets", "data", "model", "objective",
                                              "optimisation", "run"}));
}

TEST(RunFlags, SetRunSettingReachesTheConfigAndTheResolution) {
  RunConfig config;
  Resolution resolution;
  SetRunSetting("resolution.epochs", 3, &config, &resolution, "--epochs");
  SetRunSetting("resolution.num_classes", 5, &config, &resolution, "--num_classes");
  SetRunSetting("model.blocks", 2, &config, &resolution, "--blocks");
  EXPECT_EQ(resolution.epochs, 3);
  EXPECT_EQ(resolution.num_classes, 5);
  EXPECT_EQ(config.trainer.model.flow.blocks, 2);
  EXPECT_EQ(testing::ErrorOf<ConfigError>(
                [&] { SetRunSetting("resolution.epochs", 1.5, &config, &resolution, "--epochs"); }),
            "--epochs: resolution.epochs: expected an integer, got 1.5");
  EXPECT_EQ(testing::ErrorOf<ConfigError>(
                [&] { SetRunSetting("resolution.steps", 1, &config, &resolution, "s"); }),
            "s: resolution.steps: no such setting");
}

}  // namespace
}  // namespace flowclas::train
