#ifndef FLOWCLAS_TRAIN_TRAINING_RUN_H_
#define FLOWCLAS_TRAIN_TRAINING_RUN_H_

// A training run in its run folder (model_io/run_folder.h): the loader on the inputs a RunConfig
// names, the Trainer, the JSONL log and the checkpoints.
//
//   RunInputs inputs = OpenRunInputs(config.data);       // training set, outlier bank, encoder
//   ResolveRunConfig(&config, inputs, {.epochs = 600});  // C, K and the step count from them
//   TrainingRun run(config, inputs, run_dir);            // a new run: writes config.json
//   run.Train({.on_step = show_progress, .should_stop = interrupted});
//
//   TrainingRun resumed(config, inputs, run_dir, run_dir + "/checkpoint.bin");   // continues
//
// Train() logs every step to log.jsonl (loss terms, lr, gradient norm, it/s, the process's peak
// RSS so far; on the steps s with s % diagnose_every == 0 a "diagnostics" object too,
// train/diagnostics.h; a resumed run first
// drops the lines of the steps after its checkpoint, so each step is logged once), writes a
// checkpoint every `checkpoint_every` steps, at the last step and when should_stop() says so,
// and returns whether the run is complete. Checkpoints are the Trainer's state plus the encoder
// spec ("config.encoder", what flowclas_infer / _eval encode with); they are written atomically.
//
// Over N ranks (DataParallelOptions, train/data_parallel.h) every rank builds the same
// TrainingRun on the same run folder (rank 0 chose it; on several machines it must be on a shared
// file system to resume) and trains its shard of each batch; rank 0 alone writes config.json,
// log.jsonl and the checkpoints, whose training state is the same at any N, so a run resumes at
// another N with the same global batch. The ranks agree after every step whether to stop (one
// rank's should_stop() stops them all at the same step) and compare their parameters' checksum
// every check_sync_every steps (RanksDivergedError when they differ). The log's loss terms are
// the ranks' means, its "n" the sum of the ranks' contrastive set sizes, its "batch" the names
// of every rank's samples in the global batch's order (gathered to rank 0 after the step, so the
// training itself is untouched), and it records the gradient averaging (GradientSyncTiming,
// train/gradient_reducer.h): "sync_s" the reducer's time in the step, "sync_wait_s" of it waiting
// after the backward, "sync_comm_s" from the first bucket's start to the last sum's end,
// "sync_buckets", "sync_early" (started during the backward) and "sync_redone".

#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "data/dataset.h"
#include "data/outlier_bank.h"
#include "encoders/encoder.h"
#include "model_io/run_folder.h"
#include "train/data_parallel.h"
#include "train/run_config.h"
#include "train/trainer.h"

namespace flowclas::train {

struct RunInputs {
  std::shared_ptr<const data::Dataset> inliers;
  std::shared_ptr<const data::OutlierBank> outliers;
  std::shared_ptr<const encoders::Encoder> encoder;
};

// Opens the three specs of `data`; throws naming the spec and the problem.
RunInputs OpenRunInputs(const DataConfig& data);

struct Resolution {
  int64_t num_classes = 0;  // K; 0 = the training set's
  int64_t epochs = 600;     // when the step count is 0: epochs x (training images / batch)
};

// Fills in what the inputs decide: C (the encoder's channels), the heads the mode needs for K
// classes (ModelForMode), and the step count when config->trainer.schedule.total_steps is 0.
void ResolveRunConfig(RunConfig* config, const RunInputs& inputs, const Resolution& resolution);

struct RunHooks {
  std::function<void(const StepReport&)> on_step;  // after each step is logged (progress)
  std::function<bool()> should_stop;               // after each step: stop with a checkpoint
};

class TrainingRun {
 public:
  // `config` resolved; it is validated first (Validate, train/run_config.h: ConfigError naming
  // the key path), for the number of ranks of `parallel`. A new run when `resume_from` is empty:
  // writes <run_dir>/config.json as
  // {"config": ToJson(config), "command": command} (`command` a record of how it was started, e.g.
  // the flags). Otherwise restores the Trainer from the checkpoint `resume_from`, then rewrites
  // config.json with `config` (the mutable settings may have changed) and appends `command` to
  // its "resumed" list.
  TrainingRun(const RunConfig& config, const RunInputs& inputs, const std::string& run_dir,
              const std::string& resume_from = "",
              const nlohmann::json& command = nlohmann::json::object(),
              const DataParallelOptions& parallel = {});

  // Trains to the last step or until hooks.should_stop(); true when the run is complete.
  bool Train(const RunHooks& hooks = {});

  const Trainer& trainer() const { return trainer_; }
  const RunConfig& config() const { return config_; }
  const std::string& run_dir() const { return folder_.dir(); }
  const std::string& checkpoint_path() const { return folder_.checkpoint(); }
  void SaveCheckpoint() const;

 private:
  bool writer() const { return !parallel_.group || parallel_.group->is_root(); }

  RunConfig config_;
  RunInputs inputs_;
  DataParallelOptions parallel_;
  model_io::RunFolder folder_;
  Trainer trainer_;
};

// The saved configuration of a run folder (its config.json); throws ConfigError naming the file.
RunConfig LoadRunConfig(const std::string& run_dir);

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_TRAINING_RUN_H_
