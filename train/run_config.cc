#include "train/run_config.h"

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <type_traits>
#include <utility>

#include "graph/enum_names.h"
#include "layers/named_flows.h"
#include "model_io/architecture.h"
#include "model_io/json_fields.h"
#include "train/mode_spec.h"
#include "train/run_flags.h"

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
    r.Added("precision", c.precision, ConvPrecision::kF32);
  });
}

// Walks the field lists collecting every key path.
class PathLister {
 public:
  PathLister(std::string prefix, std::vector<std::string>* paths)
      : prefix_(std::move(prefix)), paths_(paths) {}
  template <typename V>
  void operator()(const char* key, V&) {
    paths_->push_back(Path(key));
  }
  template <typename V>
  void Added(const char* key, V& value, const V&) {
    (*this)(key, value);
  }
  template <typename Fields>
  void Object(const char* key, Fields&& fields) {
    PathLister sub(Path(key), paths_);
    fields(sub);
  }

 private:
  std::string Path(const char* key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  std::string prefix_;
  std::vector<std::string>* paths_;
};

// Walks the field lists to the field at `path` and reads `value` into it with the JSON reader,
// so that a setting set by path is checked as one read from config.json.
class SettingWriter {
 public:
  SettingWriter(const std::string& path, const nlohmann::json& value, const std::string& source,
                std::string prefix, bool* found)
      : path_(path), value_(value), source_(source), prefix_(std::move(prefix)), found_(found) {}
  template <typename V>
  void operator()(const char* key, V& field) {
    if (Path(key) != path_) return;
    nlohmann::json one = nlohmann::json::object();
    one[key] = value_;
    model_io::JsonFieldReader(one, source_, prefix_)(key, field);
    *found_ = true;
  }
  template <typename V>
  void Added(const char* key, V& field, const V&) {
    (*this)(key, field);
  }
  template <typename Fields>
  void Object(const char* key, Fields&& fields) {
    const std::string object = Path(key);
    if (path_.compare(0, object.size() + 1, object + ".") != 0) return;
    SettingWriter sub(path_, value_, source_, object, found_);
    fields(sub);
  }

 private:
  std::string Path(const char* key) const { return prefix_.empty() ? key : prefix_ + "." + key; }
  const std::string& path_;
  const nlohmann::json& value_;
  const std::string& source_;
  std::string prefix_;
  bool* found_;
};

// The shortest text that reads back as `v`: "0", "1e-06", "0.1", "nan".
std::string Text(double v) {
  char text[32];
  for (int digits = 1; digits <= 17; ++digits) {
    std::snprintf(text, sizeof(text), "%.*g", digits, v);
    if (std::strtod(text, nullptr) == v) break;
  }
  return text;
}
template <typename I, typename = std::enable_if_t<std::is_integral_v<I>>>
std::string Text(I v) {
  return std::to_string(v);
}

[[noreturn]] void Fail(const std::string& path, const std::string& problem) {
  throw InvalidSetting(path, problem);
}

// The ranges. Written as !(in range) so that NaN is out of every range.
void AtLeast(const char* path, int64_t value, int64_t min) {
  if (!(value >= min)) Fail(path, "must be >= " + Text(min) + ", got " + Text(value));
}
void Positive(const char* path, double value) {
  if (!(value > 0)) Fail(path, "must be > 0, got " + Text(value));
}
void NonNegative(const char* path, double value) {
  if (!(value >= 0)) Fail(path, "must be >= 0, got " + Text(value));
}
void Probability(const char* path, double value) {
  if (!(value >= 0 && value <= 1)) Fail(path, "must be in [0, 1], got " + Text(value));
}

void ValidateData(const DataConfig& d, int ranks) {
  const data::TrainLoaderOptions& l = d.loader;
  AtLeast("data.loader.batch_size", l.batch_size, 1);
  AtLeast("data.loader.threads", l.num_threads, 0);
  AtLeast("data.loader.prefetch", l.prefetch, 1);
  const data::CopyPasteOptions& m = l.mix;
  // The crop need not be a multiple of the encoder's stride: an encoder pads its input up to its
  // own multiple (encoders/encoder.h), as the official 512 x 1024 crops are for the ViT's 14.
  AtLeast("data.loader.mix.height", m.height, 1);
  AtLeast("data.loader.mix.width", m.width, 1);
  for (double f : m.scale_factors)
    if (!(f > 0)) Fail("data.loader.mix.scale_factors", "must all be > 0, got " + Text(f));
  Positive("data.loader.mix.min_scale", m.min_scale);
  Positive("data.loader.mix.max_scale", m.max_scale);
  Probability("data.loader.mix.hflip_probability", m.hflip_probability);
  Probability("data.loader.mix.vflip_probability", m.vflip_probability);
  Probability("data.loader.mix.gray_outlier_probability", m.gray_outlier_probability);

  if (!m.continuous_scale && m.scale_factors.empty())
    Fail("data.loader.mix.scale_factors",
         "must hold a factor to draw from (or set data.loader.mix.continuous_scale), got none");
  if (!(m.min_scale <= m.max_scale))
    Fail("data.loader.mix.max_scale", "must be >= data.loader.mix.min_scale (" + Text(m.min_scale) +
                                          "), got " + Text(m.max_scale));
  // Every rank takes an equal share of the global batch.
  if (l.batch_size % ranks != 0)
    Fail("data.loader.batch_size", "must be divisible by the " + std::to_string(ranks) +
                                       " ranks that share it, got " + Text(l.batch_size));
}

void ValidateTrainer(const TrainerOptions& t, bool resolved) {
  const FlowClasModelOptions& m = t.model;
  AtLeast("model.channels", m.flow.channels, 1);
  AtLeast("model.blocks", m.flow.blocks, 1);
  if (m.flow.blocks > kMaxFlowLayers)
    Fail("model.blocks", "must be <= " + std::to_string(kMaxFlowLayers) + " (the most layers a " +
                             "flow may have), got " + Text(m.flow.blocks));
  Positive("model.clamp", m.flow.coupling.clamp);
  if (!m.flow.spec.empty()) try {
      ResolveFlowSpec(m.flow.spec, {m.flow.blocks, m.flow.subnet, m.flow.coupling});
    } catch (const FlowSpecError& e) {
      Fail("model.flow", e.what());
    }
  AtLeast("model.projection_channels", m.projection_channels, 0);
  AtLeast("model.num_classes", m.num_classes, 0);
  const HybridObjectiveOptions& o = t.objective;
  NonNegative("objective.alpha", o.alpha);
  NonNegative("objective.ce_weight", o.ce_weight);
  NonNegative("objective.lovasz_weight", o.lovasz_weight);
  NonNegative("objective.outlier_min_weight", o.outlier_min_weight);
  Positive("objective.tau", o.contrastive.tau);
  AtLeast("objective.max_views", o.contrastive.max_views, 1);
  const ScheduleOptions& s = t.schedule;
  Positive("optimisation.max_lr", s.max_lr);
  // The one-cycle schedule has a first and a last step; 0 before resolution: from the epochs.
  if (resolved || s.total_steps != 0) AtLeast("optimisation.total_steps", s.total_steps, 2);
  if (!(s.warmup_fraction > 0 && s.warmup_fraction < 1))
    Fail("optimisation.warmup_fraction", "must be in (0, 1), got " + Text(s.warmup_fraction));
  Positive("optimisation.start_div", s.start_div);
  Positive("optimisation.final_div", s.final_div);
  for (const auto& [path, beta] : {std::pair{"optimisation.beta1_max", s.beta1_max},
                                   std::pair{"optimisation.beta1_min", s.beta1_min}})
    if (!(beta >= 0 && beta < 1)) Fail(path, "must be in [0, 1), got " + Text(beta));
  NonNegative("optimisation.weight_decay", t.weight_decay);
  NonNegative("optimisation.clip_norm", t.clip_norm);
  Positive("optimisation.head_lr_scale", t.head_lr_scale);
  AtLeast("optimisation.head_warmup_steps", t.head_warmup_steps, 0);
  AtLeast("optimisation.segmentation_fade_start", t.segmentation_fade_start, 0);

  const ModeSpec& spec = SpecOf(t.mode);
  const std::string mode = std::string("mode ") + NameOf(t.mode);
  const int64_t steps = s.total_steps;  // 0: not resolved yet
  // The heads' warm-up freezes the flow, so it needs heads and must leave flow steps.
  if (t.head_warmup_steps > 0 && steps > 0 && t.head_warmup_steps >= steps)
    Fail("optimisation.head_warmup_steps", "must be below optimisation.total_steps (" +
                                               Text(steps) + "), got " + Text(t.head_warmup_steps));
  if (t.head_warmup_steps > 0 && !spec.trains_heads())
    Fail("optimisation.head_warmup_steps", mode +
                                               " trains no head, so it has no heads' warm-up; "
                                               "got " +
                                               Text(t.head_warmup_steps));
  // The fade falls to 0 at the last step, so it must start before it.
  const int64_t fade = t.segmentation_fade_start;
  if (fade > 0 && steps > 0 && fade >= steps - 1)
    Fail("optimisation.segmentation_fade_start",
         "must be below the last step, optimisation.total_steps - 1 (" + Text(steps - 1) +
             "), got " + Text(fade));
  if (fade > 0 && !spec.segmentation_head())
    Fail("optimisation.segmentation_fade_start",
         mode + " has no segmentation terms to fade; got " + Text(fade));
  if (!resolved) return;
  // The model's heads are the mode's (ModelForMode builds them).
  const bool projection = m.projection_channels > 0;
  if (projection != spec.projection_head())
    Fail("model.projection_channels",
         mode +
             (spec.projection_head() ? " needs a projection head" : " trains no projection head") +
             ", the model has " + (projection ? "one" : "none") + " (got " +
             Text(m.projection_channels) + "; ModelForMode builds the heads a mode needs)");
  const bool segmentation = m.num_classes > 0;
  if (segmentation != spec.segmentation_head())
    Fail("model.num_classes", mode +
                                  (spec.segmentation_head() ? " needs a segmentation head"
                                                            : " trains no segmentation head") +
                                  ", the model has " + (segmentation ? "one" : "none") + " (got " +
                                  Text(m.num_classes) +
                                  "; ModelForMode builds the heads a mode needs)");
  if (spec.terms.segmentation == SegmentationTarget::kInlierVsOutlier && m.num_classes != 2)
    Fail("model.num_classes",
         mode + " segments inliers from outliers: must be 2, got " + Text(m.num_classes));
}

void ValidateRun(const RunConfig& c) {
  AtLeast("run.threads", c.threads, 0);
  AtLeast("run.checkpoint_every", c.checkpoint_every, 1);
  AtLeast("run.log_every", c.log_every, 1);
  AtLeast("run.diagnose_every", c.diagnose_every, 0);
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
  RunConfig config =
      ReadStruct<RunConfig>(json, source, [](auto& v, RunConfig& c) { RunConfigFields(v, c); });
  try {
    Validate(config);
  } catch (const InvalidSetting& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return config;
}

std::vector<std::string> SettingPaths() {
  std::vector<std::string> paths;
  PathLister lister("", &paths);
  RunConfig config;
  RunConfigFields(lister, config);
  return paths;
}

void SetSetting(RunConfig* config, const std::string& path, const nlohmann::json& value,
                const std::string& source) {
  bool found = false;
  SettingWriter writer(path, value, source, "", &found);
  RunConfigFields(writer, *config);
  if (!found) throw ConfigError(source + ": " + path + ": no such setting");
}

void Validate(const RunConfig& config, const ValidateOptions& options) {
  ValidateData(config.data, options.ranks);
  ValidateTrainer(config.trainer, options.resolved);
  ValidateRun(config);
}

void ValidateTrainerOptions(const TrainerOptions& options) { ValidateTrainer(options, true); }

const std::vector<std::string>& MutableOnResume() {
  static const std::vector<std::string> paths = [] {
    std::vector<std::string> out;
    for (const RunFlag& flag : RunFlags())
      if (flag.on_resume == OnResume::kMayChange)
        for (const std::string& path : flag.paths)
          if (path.rfind("resolution.", 0) != 0) out.push_back(path);
    return out;
  }();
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
