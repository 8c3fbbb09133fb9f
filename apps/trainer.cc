#include "apps/trainer.h"

#include <nlohmann/json.hpp>
#include <sstream>

#include "graph/ops/channels.h"
#include "optim/clip.h"

namespace flowclas::apps {

namespace {

nlohmann::json ModelJson(const FlowClasModelOptions& m) {
  return {{"channels", m.channels},
          {"blocks", m.blocks},
          {"subnet", m.subnet},
          {"clamp", m.coupling.clamp},
          {"clamp_kind", m.coupling.clamp_kind == SoftClampKind::kTanh ? "tanh" : "tanh_scaled"},
          {"projection_channels", m.projection_channels},
          {"num_classes", m.num_classes},
          {"seed", m.seed}};
}

FlowClasModelOptions ModelFromJson(const nlohmann::json& j) {
  FlowClasModelOptions m;
  m.channels = j.at("channels");
  m.blocks = j.at("blocks");
  m.subnet = j.at("subnet");
  m.coupling.clamp = j.at("clamp");
  m.coupling.clamp_kind =
      j.at("clamp_kind") == "tanh" ? SoftClampKind::kTanh : SoftClampKind::kTanhScaled;
  m.projection_channels = j.at("projection_channels");
  m.num_classes = j.at("num_classes");
  m.seed = j.at("seed");
  return m;
}

// The architecture fields that must agree between a checkpoint and the model loading it (the
// seed need not: permutations and weights are in the checkpoint).
nlohmann::json Architecture(nlohmann::json model) {
  model.erase("seed");
  return model;
}

std::vector<ParamGroup<float>> Groups(const FlowClasModel<float>& model, double weight_decay) {
  return {{model.DecayedParameters(), weight_decay}, {model.UndecayedParameters(), 0.0}};
}

}  // namespace

Trainer::Trainer(const TrainerOptions& options)
    : options_(options),
      model_(options.model),
      objective_(options.objective),
      optimizer_(Groups(model_, options.weight_decay)),
      schedule_(options.schedule),
      rng_(options.seed) {}

StepReport Trainer::Step(const data::TrainBatch& batch) {
  if (step_ >= options_.schedule.total_steps)
    throw std::out_of_range("Trainer: all " + std::to_string(options_.schedule.total_steps) +
                            " steps are done");
  const bool uses_outliers = options_.objective.mode != ObjectiveMode::kBaseline &&
                             options_.objective.mode != ObjectiveMode::kSegmentation;
  if (!model_.initialised()) {
    // Official: the first batch, mix and outlier features together.
    model_.InitializeFromData(uses_outliers ? Concat({batch.features_mix, batch.features_out}, 0)
                                            : batch.features_mix);
  }
  StepReport report;
  report.step = step_;
  report.lr = schedule_.LearningRate(step_);
  optimizer_.set_lr(report.lr);
  optimizer_.set_beta1(schedule_.Beta1(step_));
  model_.set_training(true);
  report.terms = objective_(model_, Var<float>(batch.features_mix), batch.labels_mix,
                            Var<float>(batch.features_out), batch.labels_out, &rng_);
  Backward(report.terms.loss);
  const std::vector<Var<float>> params = model_.Parameters();
  report.grad_norm =
      options_.clip_norm > 0 ? ClipGradNorm(params, options_.clip_norm) : GradNorm(params);
  try {
    optimizer_.Step();
  } catch (...) {
    optimizer_.ZeroGrad();
    throw;
  }
  optimizer_.ZeroGrad();
  if (report.terms.contrastive_skipped) ++skipped_contrastive_steps_;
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
  a.PutString("config.model", ModelJson(options_.model).dump());
  a.PutString("config.objective", ObjectiveModeName(options_.objective.mode));
  return a;
}

void Trainer::Restore(const Archive& checkpoint) {
  const nlohmann::json theirs = nlohmann::json::parse(checkpoint.GetString("config.model"));
  const nlohmann::json ours = ModelJson(options_.model);
  if (Architecture(theirs) != Architecture(ours))
    throw ArchiveError(checkpoint.source() + ": checkpoint from another configuration: model " +
                       Architecture(theirs).dump() + ", this run " + Architecture(ours).dump());
  if (checkpoint.GetString("config.objective") != ObjectiveModeName(options_.objective.mode))
    throw ArchiveError(checkpoint.source() + ": checkpoint trained with mode '" +
                       checkpoint.GetString("config.objective") + "', this run uses '" +
                       ObjectiveModeName(options_.objective.mode) + "'");
  const std::vector<int64_t>& step = checkpoint.GetInts("step");
  if (step.size() != 2 || step[0] < 0 || step[0] > options_.schedule.total_steps)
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

std::unique_ptr<FlowClasModel<float>> ModelFromCheckpoint(const Archive& checkpoint) {
  FlowClasModelOptions options;
  try {
    options = ModelFromJson(nlohmann::json::parse(checkpoint.GetString("config.model")));
  } catch (const nlohmann::json::exception& e) {
    throw ArchiveError(checkpoint.source() + ": unreadable model configuration: " + e.what());
  }
  auto model = std::make_unique<FlowClasModel<float>>(options);
  model->Load(checkpoint.Sub("model"));
  model->set_training(false);
  return model;
}

}  // namespace flowclas::apps
