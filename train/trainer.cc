#include "train/trainer.h"

#include <glog/logging.h>

#include <sstream>
#include <stdexcept>
#include <string>

#include "data/rng.h"
#include "graph/ops/channels.h"
#include "model_io/architecture.h"
#include "optim/clip.h"
#include "train/data_parallel.h"
#include "train/run_config.h"
#include "train/training_step.h"

namespace flowclas::train {

namespace {

// Decayed and undecayed parameters; with head_lr_scale != 1, each parameter of a head gets it.
std::vector<ParamGroup<float>> Groups(const FlowClasModel<float>& model, double weight_decay,
                                      double head_lr_scale) {
  std::vector<ParamGroup<float>> groups = {{model.DecayedParameters(), weight_decay},
                                           {model.UndecayedParameters(), 0.0}};
  if (head_lr_scale == 1) return groups;
  const std::vector<Var<float>> heads = model.HeadParameters();
  for (ParamGroup<float>& group : groups)
    for (const Var<float>& p : group.params) {
      group.lr_scales.push_back(Contains(heads, p) ? head_lr_scale : 1.0);
    }
  return groups;
}

// Every parameter of `params` frozen for the object's lifetime (Var::set_requires_grad).
class Frozen {
 public:
  explicit Frozen(std::vector<Var<float>> params) : params_(std::move(params)) {
    for (const Var<float>& p : params_) p.set_requires_grad(false);
  }
  ~Frozen() {
    for (const Var<float>& p : params_) p.set_requires_grad(true);
  }
  Frozen(const Frozen&) = delete;
  Frozen& operator=(const Frozen&) = delete;

 private:
  std::vector<Var<float>> params_;
};

// The options' ranges and rules (ValidateTrainerOptions: among them, the model's heads are the
// mode's, a heads' warm-up needs heads and leaves flow steps), for callers that build
// TrainerOptions themselves.
const TrainerOptions& CheckOptions(const TrainerOptions& options) {
  try {
    ValidateTrainerOptions(options);
  } catch (const InvalidSetting& e) {
    throw std::invalid_argument(std::string("Trainer: ") + e.what());
  }
  return options;
}

// The architecture fields that must agree between a checkpoint and the model loading it (the
// seed need not: permutations and weights are in the checkpoint).
nlohmann::json WithoutSeed(nlohmann::json model) {
  model.erase("seed");
  return model;
}

}  // namespace

FlowClasModelOptions ModelForMode(FlowClasModelOptions model, ObjectiveMode mode, int64_t k) {
  const ModeSpec& spec = SpecOf(mode);
  if (!spec.projection_head()) model.projection_channels = 0;
  model.num_classes = spec.head_classes(k);
  return model;
}

Trainer::Trainer(const TrainerOptions& options, const dist::ProcessGroup* group,
                 int64_t bucket_floats)
    : options_(CheckOptions(options)),
      group_(group && group->size() > 1 ? group : nullptr),
      model_(options.model),
      optimizer_(Groups(model_, options.weight_decay, options.head_lr_scale)),
      schedule_(options.schedule),
      rng_(options.seed) {
  if (group_) {
    ranks_sum_ = [g = group_](double* data, int64_t n) { g->AllreduceSum(data, n); };
    model_.set_batch_norm_sync(&ranks_sum_);
    reducer_.emplace(*group_, bucket_floats);
  }
}

void Trainer::ReduceReportedTerms(HybridResult<float>* t) const {
  if (!group_) return;
  // N below 2^53 is exact as a double, and so is its sum.
  double v[8] = {t->total, t->ml, t->nats_per_dim, t->outlier_nll, t->con, t->ce, t->lovasz,
                 static_cast<double>(t->contrastive_n)};
  group_->AllreduceSum(v, 8);
  for (int i = 0; i < 7; ++i) v[i] /= group_->size();
  t->total = v[0], t->ml = v[1], t->nats_per_dim = v[2], t->outlier_nll = v[3], t->con = v[4],
  t->ce = v[5], t->lovasz = v[6], t->contrastive_n = static_cast<int64_t>(v[7]);
}

StepReport Trainer::Step(const data::TrainBatch& batch, bool diagnose) {
  if (step_ >= options_.schedule.total_steps)
    throw std::out_of_range("Trainer: all " + std::to_string(options_.schedule.total_steps) +
                            " steps are done");
  const bool uses_outliers = SpecOf(options_.mode).uses_outliers;
  if (!model_.initialised()) {
    // Official: the first batch, mix and outlier features together; the global batch when the
    // ranks each hold a part of it.
    const Tensor<float> mix = group_ ? GatherBatch(*group_, batch.features_mix) : batch.features_mix;
    model_.InitializeFromData(
        uses_outliers
            ? Concat({mix, group_ ? GatherBatch(*group_, batch.features_out) : batch.features_out}, 0)
            : mix);
  }
  StepReport report;
  report.step = step_;
  report.lr = schedule_.LearningRate(step_);
  HybridObjectiveOptions objective = options_.objective;
  if (options_.segmentation_fade_start > 0) {
    report.segmentation_scale =
        CosineFade(step_, options_.segmentation_fade_start, options_.schedule.total_steps);
    objective.ce_weight *= report.segmentation_scale;
    objective.lovasz_weight *= report.segmentation_scale;
  }
  optimizer_.set_lr(report.lr);
  optimizer_.set_beta1(schedule_.Beta1(step_));
  model_.set_training(true);
  // In the heads' warm-up everything but the heads is a constant for this step.
  std::vector<Var<float>> frozen;
  if (step_ < options_.head_warmup_steps) {
    const std::vector<Var<float>> heads = model_.HeadParameters();
    for (const Var<float>& p : model_.Parameters())
      if (!Contains(heads, p)) frozen.push_back(p);
  }
  const Frozen freeze(std::move(frozen));
  std::mt19937_64 rank_rng;
  if (group_ && group_->rank() > 0)
    rank_rng.seed(data::SampleSeed(options_.seed, static_cast<uint64_t>(step_), group_->rank() + 1));
  report.terms = ObjectiveOnBatch(
      model_, options_.mode, objective, Var<float>(batch.features_mix), batch.labels_mix,
      Var<float>(batch.features_out), batch.labels_out,
      group_ && group_->rank() > 0 ? &rank_rng : &rng_, group_ ? &ranks_sum_ : nullptr);
  if (diagnose) report.diagnostics = DiagnoseTerms(report.terms, model_, group_);
  const std::vector<Var<float>> params = model_.Parameters();
  if (reducer_) {
    // The gradients' mean over the ranks, summed while the backward runs.
    reducer_->BeginBackward(params);
    Backward(report.terms.loss, {.after_entry = [this] { reducer_->AfterEntry(); }});
    report.sync = reducer_->FinishBackward();
    ReduceReportedTerms(&report.terms);
  } else {
    Backward(report.terms.loss);
  }
  report.grad_norm =
      options_.clip_norm > 0 ? ClipGradNorm(params, options_.clip_norm) : GradNorm(params);
  try {
    optimizer_.Step();
  } catch (...) {
    optimizer_.ZeroGrad();
    throw;
  }
  optimizer_.ZeroGrad();
  if (report.terms.contrastive_skipped) {
    ++skipped_contrastive_steps_;
    LOG(WARNING) << "Trainer: no contrastive pairs at step " << step_ << " (N = 0, L_con = 0); "
                 << skipped_contrastive_steps_ << " such steps so far";
  }
  ++step_;
  return report;
}

Archive Trainer::Checkpoint() const {
  Archive a;
  Archive model;
  model_.Save(&model);
  a.Merge("model", model);
  a.Merge("optim", optimizer_.State());
  a.PutInts("step", {step_, skipped_contrastive_steps_});
  std::ostringstream rng;
  rng << rng_;
  a.PutString("rng", rng.str());
  a.PutString("config.model", model_io::ArchitectureJson(options_.model).dump());
  a.PutString("config.objective", NameOf(options_.mode));
  return a;
}

void Trainer::Restore(const Archive& checkpoint) {
  const nlohmann::json theirs =
      model_io::ArchitectureJson(model_io::ArchitectureFromCheckpoint(checkpoint));
  const nlohmann::json ours = model_io::ArchitectureJson(options_.model);
  if (WithoutSeed(theirs) != WithoutSeed(ours))
    throw ArchiveError(checkpoint.source() + ": checkpoint from another configuration: model " +
                       WithoutSeed(theirs).dump() + ", this run " + WithoutSeed(ours).dump());
  if (checkpoint.GetString("config.objective") != NameOf(options_.mode))
    throw ArchiveError(checkpoint.source() + ": checkpoint trained with mode '" +
                       checkpoint.GetString("config.objective") + "', this run uses '" +
                       NameOf(options_.mode) + "'");
  const std::vector<int64_t>& step = checkpoint.GetInts("step");
  if (step.size() != 2 || step[0] < 0 || step[0] > options_.schedule.total_steps || step[1] < 0)
    throw ArchiveError(checkpoint.source() + ": bad step entry for a run of " +
                       std::to_string(options_.schedule.total_steps) + " steps");
  std::mt19937_64 rng;
  std::istringstream rng_state(checkpoint.GetString("rng"));
  rng_state >> rng;
  if (!rng_state) throw ArchiveError(checkpoint.source() + ": corrupt RNG state");
  // Model first (it checks every entry before changing anything), then the optimizer.
  model_.Load(checkpoint.Sub("model"));
  optimizer_.LoadState(checkpoint.Sub("optim"));
  step_ = step[0];
  skipped_contrastive_steps_ = step[1];
  rng_ = rng;
}

}  // namespace flowclas::train
