#ifndef FLOWCLAS_TRAIN_PRESETS_H_
#define FLOWCLAS_TRAIN_PRESETS_H_

// The presets of a training run, one table (presets.cc): each a name, why it exists (one line)
// and the settings it changes from the official run (OfficialRunConfig), by key path
// (train/run_flags.h), e.g. synthetic's {"model.blocks", 8} and allo's {"resolution.epochs", 50}.
// The presets are synthetic (the built-in scenes and encoder in minutes), cityscapes (the official
// run as it is), cpu (the official run on 2 CPU cores), allo (the paper's ALLO settings) and
// custom (the official run on other data); flowclas_train --help prints the table.
//
// Settings given explicitly win over a preset's: ApplyPreset leaves the key paths in `given`
// (flowclas_train passes those of the flags on its command line). A preset's heads' warm-up
// follows the run's length, which the data may decide, so it is set once the run is resolved
// (ApplyResolvedPreset).
//
//   RunConfig config = OfficialRunConfig();
//   Resolution resolution;
//   const Preset& cpu = FindPreset("cpu");
//   ApplyPreset(cpu, {}, &config, &resolution);
//   ResolveRunConfig(&config, inputs, resolution);   // train/training_run.h
//   ApplyResolvedPreset(cpu, {}, &config);

#include <cstdint>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "train/run_config.h"
#include "train/training_run.h"

namespace flowclas::train {

struct Setting {
  std::string path;      // a key path: "model.blocks", "resolution.epochs"
  nlohmann::json value;  // as config.json holds it: 8, 2e-05, "none"
};

struct Preset {
  std::string name;
  std::string why;                // one line
  std::vector<Setting> settings;  // before ResolveRunConfig
  // Once the run's length is known: optimisation.head_warmup_steps = min(head_warmup,
  // total_steps / 4) for a mode that trains heads; 0 leaves it.
  int64_t head_warmup = 0;
};

// The official run (Cityscapes + COCO, the paper's settings), which every preset changes: the
// defaults of RunConfig, with the official global batch of 16 and the length from the epochs
// (optimisation.total_steps 0; Resolution's 600). flowclas_train's flag defaults are its values.
RunConfig OfficialRunConfig();

// Every preset, in --help order.
const std::vector<Preset>& Presets();
// Throws ConfigError naming the valid names.
const Preset& FindPreset(const std::string& name);

// Sets `preset`'s settings on `config` and `resolution` except those whose key paths are in
// `given`, and records its name in config->preset. Returns the settings it set.
std::vector<Setting> ApplyPreset(const Preset& preset, const std::set<std::string>& given,
                                 RunConfig* config, Resolution* resolution);
// After ResolveRunConfig: the preset's heads' warm-up (above), unless `given` holds its path.
// Returns the settings it set.
std::vector<Setting> ApplyResolvedPreset(const Preset& preset, const std::set<std::string>& given,
                                         RunConfig* config);

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_PRESETS_H_
