#ifndef FLOWCLAS_TRAIN_RUN_FLAGS_H_
#define FLOWCLAS_TRAIN_RUN_FLAGS_H_

// The flags of flowclas_train as one table: each flag, the settings it sets (by key path) and
// what --resume lets it do. The binary builds its RunConfig through this table, lists its --help
// groups and the flags --resume allows from it, and names the flag of a setting at fault; the
// resume check (MutableOnResume, ChangedOnResume in run_config.h) reads it too.
//
//   flag            sets                                                  with --resume
//   --blocks        model.blocks                                          kFixed
//   --seed          data.loader.seed, model.seed, optimisation.sampler_seed  kFixed
//   --steps         optimisation.total_steps                              kMayChange
//   --epochs        resolution.epochs                                     kMayChange
//   --run_dir       (nothing: where this invocation writes)               kInvocation
//
// Key paths are those of config.json's "config" object (ToJson in run_config.h), and, under
// "resolution.", the two inputs of ResolveRunConfig (Resolution in training_run.h):
// "resolution.epochs" (the run's length when optimisation.total_steps is 0) and
// "resolution.num_classes" (K; model.num_classes is the segmentation head's, from the mode).
//
//   SetRunSetting("model.blocks", 8, &config, &resolution, "--blocks");
//   const RunFlag* flag = FlagFor("objective.tau");   // --tau

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "train/run_config.h"
#include "train/training_run.h"

namespace flowclas::train {

enum class OnResume {
  kFixed,       // the run's setting: a resumed run keeps it; given with --resume, it must agree
  kMayChange,   // the run's, but no finished step depends on it (the length, threads, intervals):
                // a resumed run keeps it unless given
  kInvocation,  // this invocation's, not the run's (where it writes, when it stops, how the ranks
                // talk): never taken from the saved run, free to give
};

struct RunFlag {
  std::string name;                // "blocks" for --blocks
  std::string topic;               // its group in --help: "data", "model", ...
  std::vector<std::string> paths;  // the settings it sets; none for an invocation flag or --preset
  OnResume on_resume;
};

// Every flag flowclas_train defines, in --help order (grouped by topic).
const std::vector<RunFlag>& RunFlags();
// The row of flag `name` (without "--"); null when the table has none.
const RunFlag* FindRunFlag(const std::string& name);
// The flag that sets the setting at `path`; null when no flag does.
const RunFlag* FlagFor(const std::string& path);

// Sets the setting at key path `path` (above) to `value`, read as config.json is read (its type,
// an enum's names); throws ConfigError naming `source` (where the value came from) and the path.
void SetRunSetting(const std::string& path, const nlohmann::json& value, RunConfig* config,
                   Resolution* resolution, const std::string& source);

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_RUN_FLAGS_H_
