#include "train/run_flags.h"

#include <algorithm>
#include <string>

#include "model_io/json_fields.h"

namespace flowclas::train {

const std::vector<RunFlag>& RunFlags() {
  using R = OnResume;
  static const std::vector<RunFlag> flags = {
      // --preset chooses the preset (train/presets.h); config.preset records its name.
      {"preset", "presets", {}, R::kFixed},
      {"data", "data", {"data.inliers"}, R::kFixed},
      {"outliers", "data", {"data.outliers"}, R::kFixed},
      {"encoder", "data", {"data.encoder"}, R::kFixed},
      {"crop_height", "data", {"data.loader.mix.height"}, R::kFixed},
      {"crop_width", "data", {"data.loader.mix.width"}, R::kFixed},
      {"batch", "data", {"data.loader.batch_size"}, R::kFixed},
      {"loader_threads", "data", {"data.loader.threads"}, R::kMayChange},
      {"seed", "data", {"data.loader.seed", "model.seed", "optimisation.sampler_seed"}, R::kFixed},
      {"flow", "model", {"model.flow"}, R::kFixed},
      {"blocks", "model", {"model.blocks"}, R::kFixed},
      {"subnet", "model", {"model.subnet"}, R::kFixed},
      {"clamp", "model", {"model.clamp"}, R::kFixed},
      {"clamp_kind", "model", {"model.clamp_kind"}, R::kFixed},
      {"input_norm", "model", {"model.input_norm"}, R::kFixed},
      {"proj_dim", "model", {"model.projection_channels"}, R::kFixed},
      {"num_classes", "model", {"resolution.num_classes"}, R::kFixed},
      {"invertible_backward", "model", {"model.invertible_backward"}, R::kFixed},
      {"mode", "objective", {"objective.mode"}, R::kFixed},
      {"alpha", "objective", {"objective.alpha"}, R::kFixed},
      {"tau", "objective", {"objective.tau"}, R::kFixed},
      {"max_views", "objective", {"objective.max_views"}, R::kFixed},
      {"ce_weight", "objective", {"objective.ce_weight"}, R::kFixed},
      {"lovasz_weight", "objective", {"objective.lovasz_weight"}, R::kFixed},
      {"seg_fade_start", "objective", {"optimisation.segmentation_fade_start"}, R::kFixed},
      {"lovasz_norm", "objective", {"objective.lovasz_norm"}, R::kFixed},
      {"nll", "objective", {"objective.nll"}, R::kFixed},
      {"lr", "optimisation", {"optimisation.max_lr"}, R::kFixed},
      {"head_lr_scale", "optimisation", {"optimisation.head_lr_scale"}, R::kFixed},
      {"head_warmup", "optimisation", {"optimisation.head_warmup_steps"}, R::kFixed},
      {"steps", "optimisation", {"optimisation.total_steps"}, R::kMayChange},
      {"epochs", "optimisation", {"resolution.epochs"}, R::kMayChange},
      {"warmup", "optimisation", {"optimisation.warmup_fraction"}, R::kFixed},
      {"weight_decay", "optimisation", {"optimisation.weight_decay"}, R::kFixed},
      {"clip_norm", "optimisation", {"optimisation.clip_norm"}, R::kFixed},
      {"run_dir", "run", {}, R::kInvocation},
      {"runs_root", "run", {}, R::kInvocation},
      {"resume", "run", {}, R::kInvocation},
      {"checkpoint_every", "run", {"run.checkpoint_every"}, R::kMayChange},
      {"stop_after", "run", {}, R::kInvocation},
      {"log_every", "run", {"run.log_every"}, R::kMayChange},
      {"diagnose_every", "run", {"run.diagnose_every"}, R::kMayChange},
      {"threads", "run", {"run.threads"}, R::kMayChange},
      {"precision", "run", {"run.precision"}, R::kFixed},
      {"check_sync_every", "run", {}, R::kInvocation},
      {"bucket_mib", "run", {}, R::kInvocation},
  };
  return flags;
}

const RunFlag* FindRunFlag(const std::string& name) {
  const std::vector<RunFlag>& flags = RunFlags();
  const auto it =
      std::find_if(flags.begin(), flags.end(), [&](const RunFlag& f) { return f.name == name; });
  return it == flags.end() ? nullptr : &*it;
}

const RunFlag* FlagFor(const std::string& path) {
  for (const RunFlag& f : RunFlags())
    if (std::find(f.paths.begin(), f.paths.end(), path) != f.paths.end()) return &f;
  return nullptr;
}

void SetRunSetting(const std::string& path, const nlohmann::json& value, RunConfig* config,
                   Resolution* resolution, const std::string& source) {
  int64_t* input = path == "resolution.epochs"        ? &resolution->epochs
                   : path == "resolution.num_classes" ? &resolution->num_classes
                                                      : nullptr;
  if (!input) return SetSetting(config, path, value, source);
  // Read as a setting of config.json is: the strict reader's type and range checks.
  const std::string key = path.substr(std::string("resolution.").size());
  model_io::JsonFieldReader({{key, value}}, source, "resolution")(key.c_str(), *input);
}

}  // namespace flowclas::train
