#ifndef FLOWCLAS_TRAIN_RUN_CONFIG_H_
#define FLOWCLAS_TRAIN_RUN_CONFIG_H_

// The configuration of a training run, complete: what it reads (data, outliers, encoder, loader
// and copy-paste settings), what it trains (model, mode, objective, schedule, optimiser) and how
// it runs (threads, checkpoint and log intervals). A run folder's config.json holds it, and
// resuming a run reads it back, so `flowclas_train --resume=RUN` needs nothing else.
//
// JSON round trips are strict: reading a configuration refuses a missing key, a key it does not
// know, a value of the wrong type and an enum name outside the enum's name table, with an error
// that names the key's path and, for an enum, the valid names:
//   "runs/a/config.json: model.clamp_kind: unknown value 'tanh2' (valid: tanh, tanh_scaled)"
// Each struct's fields are listed once (run_config.cc) and walked by the writer and the reader.
//
// Validate checks every numeric setting's range and every rule between settings, with an error
// naming the key path (InvalidSetting):
//   "objective.tau: must be > 0, got 0"
//   "optimisation.head_warmup_steps: must be below optimisation.total_steps (4), got 4"
// RunConfigFromJson runs it on what it reads; flowclas_train on what its flags give (naming the
// flag, train/run_flags.h); a TrainingRun on its configuration and the Trainer on its options
// (ValidateTrainerOptions).
//
// On resume only the settings that cannot change a finished step may differ from the saved run
// (MutableOnResume, the settings of flowclas_train's kMayChange flags, train/run_flags.h): the
// step count (to extend a run), compute and loader threads, the log and checkpoint and
// diagnostics intervals. ChangedOnResume lists every other setting that differs.
//
//   RunConfig c = RunConfigFromJson(ReadJsonFile(dir + "/config.json"), dir + "/config.json");
//   WriteJsonFile(dir + "/config.json", ToJson(c));
//   SetSetting(&c, "model.blocks", 8, "my tool");  // one setting by key path

#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "data/train_loader.h"
#include "graph/archive.h"
#include "graph/ops/conv2d.h"
#include "layers/flowclas_model.h"
#include "model_io/json_fields.h"
#include "train/trainer.h"

namespace flowclas::train {

using model_io::ConfigError;  // a setting missing, unknown, mistyped or out of range

struct DataConfig {
  std::string inliers = "synthetic:train";  // anomaly-free training set (data/dataset_spec.h)
  std::string outliers = "synthetic";       // outlier bank for Outlier Exposure
  std::string encoder = "builtin";          // frozen encoder (encoders/encoder_factory.h)
  // Batch size, seed, threads, prefetch, shuffle and the copy-paste options (crop size, scale
  // factors, flips, ALLO options). keep_images and start_step are not configuration.
  data::TrainLoaderOptions loader;
};

struct RunConfig {
  std::string preset = "custom";  // the preset the settings came from (a record, not a setting)
  DataConfig data;
  TrainerOptions trainer;         // model (C and K resolved), mode, objective, schedule, AdamW
  int threads = 0;                // compute threads; 0 = all cores
  // The convolutions' products: f32, or bf16 inputs with f32 accumulation (graph/ops/conv2d.h)
  // where the CPU has bf16 kernels (flowclas_train runs f32 elsewhere and says so).
  ConvPrecision precision = ConvPrecision::kF32;
  int64_t checkpoint_every = 200;
  int log_every = 10;             // steps between log lines when not on a terminal
  int64_t diagnose_every = 0;     // steps between per-term gradient diagnostics; 0 = off
};

nlohmann::json ToJson(const RunConfig& config);
// `source` names where the JSON came from in errors. Validates what it read (Validate, with one
// rank). Throws ConfigError.
RunConfig RunConfigFromJson(const nlohmann::json& json, const std::string& source);

// Every key path of a RunConfig ("preset", "data.inliers", ..., "run.diagnose_every"), the
// settings ToJson leaves out at their old value included.
std::vector<std::string> SettingPaths();
// Sets the setting at `path` to `value`, read as RunConfigFromJson reads it (its type, an enum's
// names); throws ConfigError naming `source` and the path, also for a path that names no setting.
void SetSetting(RunConfig* config, const std::string& path, const nlohmann::json& value,
                const std::string& source);

// A setting out of its range or against another one; what() is "<path>: <problem>".
class InvalidSetting : public ConfigError {
 public:
  InvalidSetting(const std::string& path, const std::string& problem)
      : ConfigError(path + ": " + problem), path_(path), problem_(problem) {}
  const std::string& path() const { return path_; }        // "objective.tau"
  const std::string& problem() const { return problem_; }  // "must be > 0, got 0"

 private:
  std::string path_, problem_;
};

struct ValidateOptions {
  int ranks = 1;  // the processes that split each batch (data.loader.batch_size must divide)
  // false: a configuration before ResolveRunConfig, which sets the heads the mode needs
  // (model.projection_channels, model.num_classes) and a step count of 0 (from the epochs): the
  // heads' rules wait for it, and optimisation.total_steps may be 0.
  bool resolved = true;
};

// Throws InvalidSetting for the first setting out of range or against another one.
void Validate(const RunConfig& config, const ValidateOptions& options = {});
// The part of Validate on a Trainer's options (the model, objective and optimisation settings),
// resolved; the Trainer checks its options with it.
void ValidateTrainerOptions(const TrainerOptions& options);

// The key paths that may differ between a saved run and its resumption.
const std::vector<std::string>& MutableOnResume();
// The key paths ("model.blocks", "data.loader.mix.height") whose values differ between `saved`
// and `resumed`, leaving out MutableOnResume(); empty when the resumption may go on.
std::vector<std::string> ChangedOnResume(const RunConfig& saved, const RunConfig& resumed);

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_RUN_CONFIG_H_
