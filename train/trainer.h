#ifndef FLOWCLAS_TRAIN_TRAINER_H_
#define FLOWCLAS_TRAIN_TRAINER_H_

// Trainer: one FlowCLAS training step after another, and the training state that resumes them.
//
// A step, on a batch from data::TrainLoader (mix features + labels, outlier features + labels):
//   0. (first step only) Actnorm's data-dependent init on the features the mode trains on (mix
//      and outlier features together when the mode uses x_out, train/mode_spec.h);
//   1. lr and beta1 from the schedule for this step (and the segmentation weights' fade);
//   2. the objective on the batch (train/training_step.h) -> the loss and its terms (on a
//      diagnosed step, also each term's own gradient: train/diagnostics.h);
//   3. Backward; optional global gradient-norm clipping; AdamW step (groups: weight decay on the
//      heads' weights and mu, log sigma only; the heads' lr optionally scaled); gradients cleared.
// A non-finite loss term or gradient throws NonFiniteError (naming it) before any parameter moves.
//
// The training state, all of it in Checkpoint(): the model (parameters, Actnorm flags,
// permutations, BatchNorm statistics), AdamW's moments and step, the step count (the schedule's
// position), the contrastive sampler's RNG, the count of steps without contrastive pairs, and the
// model's architecture and mode, which Restore() compares with its own so that a checkpoint from
// another configuration is refused with the difference. The loader needs no state: its batches
// depend only on the seed and the step (start it at step()).
//
//   Trainer trainer(options);                 // options.model from ModelForMode(...)
//   StepReport r = trainer.Step(loader.Next());
//   trainer.Checkpoint().Save(path);  ...  trainer.Restore(Archive::Load(path));
//
// Data parallelism (train/data_parallel.h), with a dist::ProcessGroup of N > 1 ranks, each
// stepping on its B/N slots of the same global batch: Actnorm's init runs on the global first
// batch (gathered from the ranks, in the order one process would see it); the segmentation
// head's BatchNorm is synchronised over the ranks; L_ce is weighted by the rank's share of the
// batch's valid pixels (HybridInputs::ranks); the gradients are averaged over the ranks
// before the norm, the clipping and AdamW, so every rank takes the same step; rank r > 0 draws
// step s's contrastive sets from its own stream SampleSeed(seed, s, r + 1) and rank 0 from the
// checkpointed generator, as one process does; the StepReport's loss terms are the ranks'
// means and its contrastive N the sum of the ranks' (each rank's sets hold N_r rows each). The
// checkpoint holds nothing per rank: any rank's is the run's, at any N.

#include <cstdint>
#include <memory>
#include <optional>
#include <random>

#include "data/train_loader.h"
#include "dist/process_group.h"
#include "graph/archive.h"
#include "layers/flowclas_model.h"
#include "losses/hybrid_objective.h"
#include "optim/adamw.h"
#include "optim/schedule.h"
#include "train/diagnostics.h"
#include "train/gradient_reducer.h"
#include "train/mode_spec.h"

namespace flowclas::train {

struct TrainerOptions {
  FlowClasModelOptions model;  // its heads must be the mode's (ModelForMode)
  ObjectiveMode mode = ObjectiveMode::kFull;
  HybridObjectiveOptions objective;  // alpha, weights, the terms' options [official]
  ScheduleOptions schedule;          // max_lr and total_steps; official one-cycle shape
  double weight_decay = 1e-5;        // on the decayed group only [official]
  double clip_norm = 0;              // global gradient-norm clip; 0 = off [official: off]
  // The heads' (projection, segmentation) learning rate as a multiple of the flow's [official 1].
  // On a short budget the heads otherwise move too little to give the flow a useful gradient.
  double head_lr_scale = 1;
  // The heads' warm-up: for the first steps, only the projection and segmentation heads learn;
  // the input norm, the flow and the base are frozen (no gradient, no update, their AdamW step
  // counts do not advance) [official 0: none]. The flow starts as the identity, so the heads
  // first learn on the encoder's own features, and the flow's first updates then come through
  // heads that already separate. Must be below the run's steps; modes without heads refuse it.
  int64_t head_warmup_steps = 0;
  // The segmentation terms' fade: from this step on, the CE and Lovasz weights
  // (objective.ce_weight, objective.lovasz_weight) fall along a cosine to 0 at the last step
  // (CosineFade, optim/schedule.h); 0 = no fade, the weights hold all run [official 0]. The
  // segmentation head then shapes z early and leaves the late steps to L_ml and L_con. Needs a
  // mode with a segmentation head and a step left after it to fade over.
  int64_t segmentation_fade_start = 0;
  uint64_t seed = 0;                 // the contrastive sampler
};

// `model` with the heads `mode` needs for a training set of `k` classes: the projection head
// (model.projection_channels, C') only for the contrastive modes, a segmentation head of
// SpecOf(mode).head_classes(k) classes.
FlowClasModelOptions ModelForMode(FlowClasModelOptions model, ObjectiveMode mode, int64_t k);

struct StepReport {
  int64_t step = 0;  // the step just taken (0-based)
  double lr = 0;
  double segmentation_scale = 1;  // the factor on the CE and Lovasz weights at this step
  double grad_norm = 0;  // before clipping
  HybridResult<float> terms;  // over N ranks: the ranks' means; contrastive_n their sum
  GradientSyncTiming sync;  // averaging the gradients over the ranks (zeros in one process)
  std::optional<StepDiagnostics> diagnostics;  // on a diagnosed step (train/diagnostics.h)
};

class Trainer {
 public:
  // Throws std::invalid_argument when an option is out of range (ValidateTrainerOptions,
  // train/run_config.h) or the model's heads are not the mode's. `group`: the ranks
  // of a data-parallel run (must outlive the Trainer); null: this process alone.
  // `bucket_floats`: the gradient reducer's bucket size (train/gradient_reducer.h).
  explicit Trainer(const TrainerOptions& options, const dist::ProcessGroup* group = nullptr,
                   int64_t bucket_floats = kBucketFloats);

  // `diagnose`: also measure each loss term's own gradient (train/diagnostics.h; the step taken
  // is the same bit for bit); every rank must pass the same value.
  StepReport Step(const data::TrainBatch& batch, bool diagnose = false);
  int64_t step() const { return step_; }
  const FlowClasModel<float>& model() const { return model_; }
  const TrainerOptions& options() const { return options_; }
  int ranks() const { return group_ ? group_->size() : 1; }
  int64_t skipped_contrastive_steps() const { return skipped_contrastive_steps_; }

  Archive Checkpoint() const;
  void Restore(const Archive& checkpoint);

 private:
  // The terms reported for the whole batch (the loss each rank sees is its slots'): the ranks'
  // mean of each loss term, the sum of their contrastive set sizes N.
  void ReduceReportedTerms(HybridResult<float>* terms) const;

  TrainerOptions options_;
  const dist::ProcessGroup* group_;
  CrossProcessSum ranks_sum_;  // the ranks' sum: synchronised BatchNorm, L_ce's share
  std::optional<GradientReducer> reducer_;  // with a group of more than one
  FlowClasModel<float> model_;
  AdamW<float> optimizer_;
  Schedule schedule_;
  std::mt19937_64 rng_;
  int64_t step_ = 0;
  int64_t skipped_contrastive_steps_ = 0;
};

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_TRAINER_H_
