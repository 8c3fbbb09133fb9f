#include "train/run_config.h"

#include <algorithm>
#include <limits>
#include <type_traits>
#include <utility>

#include "graph/enum_names.h"
#include "model_io/architecture.h"
#include "model_io/json_fields.h"

namespace flowclas::train {

using model_io::ArchitectureFields;
using model_io::ReadStruct;
using model_io::WriteStruct;

namespace {

// The fields of each struct, once (model_io/json_fields.h). V is JsonFieldWriter or
// JsonFieldReader.
template <typename V>
void MixFields(V& v, data::CopyPasteOptions& o) {
  v("height", o.height);
  v("width", o.width);
  v("scale_factors", o.scale_factors);
  v("continuous_scale", o.continuous_scale);
  v("min_scale", o.min_scale);
  v("max_scale", o.max_scale);
  v("hflip_probability", o.hflip_probability);
  v("vflip_probability", o.vflip_probability);
  v("ignore_outlier_background", o.ignore_outlier_background);
  v("gray_outlier_probability", o.gray_outlier_probability);
}

template <typename V>
void LoaderFields(V& v, data::TrainLoaderOptions& o) {
  v("batch_size", o.batch_size);
  v("seed", o.seed);
  v("threads", o.num_threads);
  v("prefetch", o.prefetch);
  v("shuffle", o.shuffle);
  v.Object("mix", [&](auto& m) { MixFields(m, o.mix); });
}

template <typename V>
void ObjectiveFields(V& v, TrainerOptions& t) {
  HybridObjectiveOptions& o = t.objective;
  v("mode", t.mode);
  v("alpha", o.alpha);
  v("ce_weight", o.ce_weight);
  v("lovasz_weight", o.lovasz_weight);
  v("outlier_min_weight", o.outlier_min_weight);
  v("nll", o.nll.logdet);
  v("tau", o.contrastive.tau);
  v("max_views", o.contrastive.max_views);
  v("lovasz_norm", o.lovasz.normalization);
}

template <typename V>
void OptimisationFields(V& v, TrainerOptions& t) {
  ScheduleOptions& s = t.schedule;
  v("max_lr", s.max_lr);
  v("total_steps", s.total_steps);
  v("warmup_fraction", s.warmup_fraction);
  v("start_div", s.start_div);
  v("final_div", s.final_div);
  v("cosine_warmup", s.cosine_warmup);
  v("cycle_beta1", s.cycle_beta1);
  v("beta1_max", s.beta1_max);
  v("beta1_min", s.beta1_min);
  v("weight_decay", t.weight_decay);
  v("clip_norm", t.clip_norm);
  v("sampler_seed", t.seed);
  v.Added("head_lr_scale", t.head_lr_scale, 1.0);
  v.Added("head_warmup_steps", t.head_warmup_steps, int64_t{0});
  v.Added("segmentation_fade_start", t.segmentation_fade_start, int64_t{0});
}

template <typename V>
void RunConfigFields(V& v, RunConfig& c) {
  v("preset", c.preset);
  v.Object("data", [&](auto& d) {
    d("inliers", c.data.inliers);
    d("outliers", c.data.outliers);
    d("encoder", c.data.encoder);
    d.Object("loader", [&](auto& l) { LoaderFields(l, c.data.loader); });
  });
  v.Object("model", [&](auto& m) {
    ArchitectureFields(m, c.trainer.model);
    m("invertible_backward", c.trainer.model.flow.invertible_backward);
  });
  v.Object("objective", [&](auto& o) { ObjectiveFields(o, c.trainer); });
  v.Object("optimisation", [&](auto& o) { OptimisationFields(o, c.trainer); });
  v.Object("run", [&](auto& r) {
    r("threads", c.threads);
    r("checkpoint_every", c.checkpoint_every);
    r("log_every", c.log_every);
    r.Added("diagnose_every", c.diagnose_every, int64_t{0});
  });
}

void Differences(const nlohmann::json& a, const nlohmann::json& b, const std::string& path,
                 std::vector<std::string>* out) {
  if (a.is_object() && b.is_object()) {
    for (const auto& [key, value] : a.items()) {
      const std::string p = path.empty() ? key : path + "." + key;
      if (b.contains(key)) {
        Differences(value, b.at(key), p, out);
      } else {
        out->push_back(p);
      }
    }
    for (const auto& [key, value] : b.items())
      if (!a.contains(key)) out->push_back(path.empty() ? key : path + "." + key);
  } else if (a != b) {
    out->push_back(path);
  }
}

}  // namespace

nlohmann::json ToJson(const RunConfig& config) {
  return WriteStruct(config, [](auto& v, RunConfig& c) { RunConfigFields(v, c); });
}

RunConfig RunConfigFromJson(const nlohmann::json& json, const std::string& source) {
  return ReadStruct<RunConfig>(json, source, [](auto& v, RunConfig& c) { RunConfigFields(v, c); });
}

const std::vector<std::string>& MutableOnResume() {
  static const std::vector<std::string> paths = {"optimisation.total_steps", "run.threads",
                                                 "run.checkpoint_every",     "run.log_every",
                                                 "run.diagnose_every",       "data.loader.threads"};
  return paths;
}

std::vector<std::string> ChangedOnResume(const RunConfig& saved, const RunConfig& resumed) {
  std::vector<std::string> all, fixed;
  Differences(ToJson(saved), ToJson(resumed), "", &all);
  const std::vector<std::string>& mutable_paths = MutableOnResume();
  for (const std::string& p : all)
    if (std::find(mutable_paths.begin(), mutable_paths.end(), p) == mutable_paths.end())
      fixed.push_back(p);
  return fixed;
}

}  // namespace flowclas::train
