#ifndef FLOWCLAS_APPS_TRAINER_H_
#define FLOWCLAS_APPS_TRAINER_H_

// Trainer: one FlowCLAS training step after another, and the checkpoint that resumes them.
//
// A step, on a batch from data::TrainLoader (mix features + labels, outlier features + labels):
//   0. (first step only) Actnorm's data-dependent init on the mix and outlier features together;
//   1. lr and beta1 from the schedule for this step;
//   2. the objective (losses/objective.h) on the model -> the loss and its terms;
//   3. Backward; optional global gradient-norm clipping; AdamW step (groups: weight decay on the
//      heads' weights and mu, log sigma only); gradients cleared.
// A non-finite loss term or gradient throws NonFiniteError (naming it) before any parameter moves.
//
// Checkpoint() holds everything a bit-for-bit resume needs: the model (parameters, Actnorm flags,
// permutations, BatchNorm statistics), AdamW's moments and step, the step count, the contrastive
// sampler's RNG state, the skipped-step counter, and the configuration, which Restore() compares
// with its own so that a checkpoint from another configuration is refused with the difference.
// The loader is resumed by starting it at step() (its batches depend only on seed and step).

#include <cstdint>
#include <random>
#include <string>

#include "data/train_loader.h"
#include "layers/flowclas_model.h"
#include "losses/objective.h"
#include "optim/adamw.h"
#include "optim/schedule.h"

namespace flowclas::apps {

struct TrainerOptions {
  FlowClasModelOptions model;
  ObjectiveOptions objective;
  ScheduleOptions schedule;   // max_lr and total_steps; official one-cycle shape
  double weight_decay = 1e-5;  // on the decayed group only [official]
  double clip_norm = 0;        // global gradient-norm clip; 0 = off [official: off]
  uint64_t seed = 0;           // the contrastive sampler
};

struct StepReport {
  int64_t step = 0;  // the step just taken (0-based)
  double lr = 0;
  double grad_norm = 0;  // before clipping
  ObjectiveResult<float> terms;
};

class Trainer {
 public:
  explicit Trainer(const TrainerOptions& options);

  StepReport Step(const data::TrainBatch& batch);
  int64_t step() const { return step_; }
  const FlowClasModel<float>& model() const { return model_; }
  const TrainerOptions& options() const { return options_; }
  int64_t skipped_contrastive_steps() const { return skipped_contrastive_steps_; }

  Archive Checkpoint() const;
  void Restore(const Archive& checkpoint);


 private:
  TrainerOptions options_;
  FlowClasModel<float> model_;
  FlowClasObjective<float> objective_;
  AdamW<float> optimizer_;
  Schedule schedule_;
  std::mt19937_64 rng_;
  int64_t step_ = 0;
  int64_t skipped_contrastive_steps_ = 0;
};

// Builds the model a checkpoint describes (for inference, in evaluation mode) and loads it.
// Throws ArchiveError naming the file.
std::unique_ptr<FlowClasModel<float>> ModelFromCheckpoint(const Archive& checkpoint);

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_TRAINER_H_
