#include "train/training_run.h"

#include <sys/resource.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>

#include "data/dataset_spec.h"
#include "data/train_loader.h"
#include "encoders/encoder_factory.h"
#include "graph/atomic_file.h"
#include "model_io/checkpoint.h"

namespace flowclas::train {

namespace {

// Keeps the lines of the log at `path` for the steps before `step` and drops the rest: steps a
// killed run logged after its last checkpoint (they are taken again) and a line torn by the kill.
void TrimLog(const std::string& path, int64_t step) {
  std::ifstream in(path);
  if (!in) return;
  std::string kept;
  for (std::string line; std::getline(in, line);) {
    const nlohmann::json record = nlohmann::json::parse(line, nullptr, /*allow_exceptions=*/false);
    if (record.is_object() && record.contains("step") && record["step"].is_number_integer() &&
        record["step"].get<int64_t>() < step)
      kept += line + "\n";
  }
  in.close();
  WriteFileAtomically(path, kept);
}

// The process's peak resident memory so far, so that growth over a run shows in its log.
double PeakRssMib() {
  rusage usage{};
  getrusage(RUSAGE_SELF, &usage);
  return usage.ru_maxrss / 1024.0;
}

// `config`, checked (Validate) before anything is built from it, over the ranks of `parallel`.
const RunConfig& Validated(const RunConfig& config, const DataParallelOptions& parallel) {
  Validate(config, {.ranks = parallel.group ? parallel.group->size() : 1});
  return config;
}

}  // namespace

RunInputs OpenRunInputs(const DataConfig& data) {
  return {data::OpenDataset(data.inliers), data::OpenOutlierBank(data.outliers),
          encoders::OpenEncoder(data.encoder)};
}

void ResolveRunConfig(RunConfig* config, const RunInputs& inputs, const Resolution& resolution) {
  TrainerOptions& t = config->trainer;
  t.model.flow.channels = inputs.encoder->channels();
  const int64_t k = resolution.num_classes > 0 ? resolution.num_classes : inputs.inliers->num_classes();
  t.model = ModelForMode(t.model, t.mode, k);
  if (t.schedule.total_steps <= 0) {
    const int64_t steps_per_epoch =
        std::max<int64_t>(1, inputs.inliers->size() / config->data.loader.batch_size);
    t.schedule.total_steps = resolution.epochs * steps_per_epoch;
  }
}

TrainingRun::TrainingRun(const RunConfig& config, const RunInputs& inputs,
                         const std::string& run_dir, const std::string& resume_from,
                         const nlohmann::json& command, const DataParallelOptions& parallel)
    : config_(Validated(config, parallel)),
      inputs_(inputs),
      parallel_(parallel),
      folder_(run_dir),
      trainer_(config.trainer, parallel.group, parallel.bucket_floats) {
  if (!resume_from.empty()) trainer_.Restore(Archive::Load(resume_from));
  if (!writer()) return;
  const std::string path = folder_.config();
  nlohmann::json record = nlohmann::json::object();
  if (resume_from.empty()) {
    record["command"] = command;
  } else {
    if (std::filesystem::exists(path)) record = model_io::ReadJsonFile(path);
    record["resumed"].push_back(command);
  }
  record["config"] = ToJson(config_);
  model_io::WriteJsonFile(path, record);
  TrimLog(folder_.log(), trainer_.step());
}

void TrainingRun::SaveCheckpoint() const {
  if (!writer()) return;
  Archive checkpoint = trainer_.Checkpoint();
  model_io::RecordEncoder(config_.data.encoder, &checkpoint);
  checkpoint.Save(checkpoint_path());
}

bool TrainingRun::Train(const RunHooks& hooks) {
  const int64_t total = config_.trainer.schedule.total_steps;
  data::TrainLoaderOptions loader_options = config_.data.loader;
  const int64_t first_step = trainer_.step();
  loader_options.start_step = first_step;
  if (parallel_.group) {
    loader_options.shard = parallel_.group->rank();
    loader_options.shards = parallel_.group->size();
  }
  data::TrainLoader loader(inputs_.inliers, inputs_.outliers, inputs_.encoder, loader_options);
  std::optional<model_io::JsonlLog> log;
  if (writer()) log.emplace(folder_.log());
  const auto start = std::chrono::steady_clock::now();
  while (trainer_.step() < total) {
    const bool diagnose =
        config_.diagnose_every > 0 && trainer_.step() % config_.diagnose_every == 0;
    data::TrainBatch batch = loader.Next();
    const StepReport r = trainer_.Step(batch, diagnose);
    // Which frames and pasted objects the step saw ("inlier+outlier", every rank's, in the global
    // batch's order), so a loss spike can be traced to its batch; the features are freed before
    // the checkpoint.
    const std::vector<std::string> batch_names =
        trainer_.ranks() > 1 ? GatherNames(*parallel_.group, batch.names) : std::move(batch.names);
    batch = data::TrainBatch();
    if (trainer_.ranks() > 1 && parallel_.check_sync_every > 0 &&
        trainer_.step() % parallel_.check_sync_every == 0)
      RequireInSync(*parallel_.group, trainer_.model().Parameters(), r.step);
    const HybridResult<float>& e = r.terms;
    const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double it_per_s = elapsed > 0 ? (r.step + 1 - first_step) / elapsed : 0.0;
    nlohmann::json line = {{"step", r.step}, {"loss", e.total}, {"ml", e.ml}, {"nats_per_dim", e.nats_per_dim},
               {"con", e.con}, {"ce", e.ce}, {"lovasz", e.lovasz}, {"n", e.contrastive_n},
               {"lr", r.lr}, {"grad_norm", r.grad_norm}, {"it_per_s", it_per_s},
               {"peak_rss_mib", PeakRssMib()}};
    if (trainer_.ranks() > 1) {
      line["sync_s"] = r.sync.seconds;
      line["sync_wait_s"] = r.sync.wait_seconds;
      line["sync_comm_s"] = r.sync.comm_seconds;
      line["sync_buckets"] = r.sync.buckets;
      line["sync_early"] = r.sync.started_in_backward;
      line["sync_redone"] = r.sync.redone;
    }
    if (config_.trainer.segmentation_fade_start > 0) line["seg_scale"] = r.segmentation_scale;
    line["batch"] = batch_names;
    if (r.diagnostics) line["diagnostics"] = ToJson(*r.diagnostics);
    if (log) log->Write(line);
    if (hooks.on_step) hooks.on_step(r);
    const bool done = trainer_.step() == total;
    bool stop = !done && hooks.should_stop && hooks.should_stop();
    if (trainer_.ranks() > 1 && !done) stop = AnyRank(*parallel_.group, stop);
    if (done || stop || trainer_.step() % config_.checkpoint_every == 0) SaveCheckpoint();
    if (stop) return false;
  }
  return true;
}

RunConfig LoadRunConfig(const std::string& run_dir) {
  const std::string path = model_io::RunFolder(run_dir).config();
  const nlohmann::json record = model_io::ReadJsonFile(path);
  if (!record.is_object() || !record.contains("config"))
    throw ConfigError(path + ": no \"config\" object (a run folder from an older version?)");
  return RunConfigFromJson(record.at("config"), path);
}

}  // namespace flowclas::train
