#include "train/run_config.h"

#include <algorithm>
#include <limits>
#include <type_traits>
#include <utility>

#include "graph/enum_names.h"

namespace flowclas::train {

namespace {

// Walks one struct's fields into a JSON object. V& because the reader below walks the same
// field lists with non-const references.
class Writer {
 public:
  template <typename V>
  void operator()(const char* key, V& value) {
    if constexpr (std::is_enum_v<V>) {
      json_[key] = NameOf(value);
    } else {
      json_[key] = value;
    }
  }
  // A field added after configurations were first written: left out while it holds the value
  // every older run had, so those records (and the checkpoints holding them) keep their bytes.
  template <typename V>
  void Added(const char* key, V& value, const V& before) {
    if (value != before) (*this)(key, value);
  }
  template <typename Fields>
  void Object(const char* key, Fields&& fields) {
    Writer sub;
    fields(sub);
    json_[key] = std::move(sub.json_);
  }
  nlohmann::json json_ = nlohmann::json::object();
};

// Reads the same fields back, strictly: every key present, of its type, none left over.
class Reader {
 public:
  Reader(const nlohmann::json& json, const std::string& source, std::string path)
      : json_(json), source_(source), path_(std::move(path)) {
    if (!json_.is_object()) Fail("", "expected a JSON object, got " + std::string(json_.type_name()));
  }

  template <typename V>
  void operator()(const char* key, V& value) {
    const nlohmann::json& j = Get(key);
    if constexpr (std::is_same_v<V, bool>) {
      if (!j.is_boolean()) Fail(key, "expected true or false, got " + j.dump());
      value = j.get<bool>();
    } else if constexpr (std::is_enum_v<V>) {
      if (!j.is_string()) Fail(key, "expected a name (" + EnumNameList<V>() + "), got " + j.dump());
      try {
        value = ParseEnum<V>(j.get<std::string>());
      } catch (const std::invalid_argument& e) {
        Fail(key, e.what());
      }
    } else if constexpr (std::is_integral_v<V>) {
      if (!j.is_number_integer()) Fail(key, "expected an integer, got " + j.dump());
      // nlohmann keeps a non-negative integer as unsigned, a negative one as signed.
      bool fits;
      if (j.is_number_unsigned()) {
        fits = j.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<V>::max());
      } else if constexpr (std::is_signed_v<V>) {
        fits = j.get<int64_t>() >= static_cast<int64_t>(std::numeric_limits<V>::min()) &&
               j.get<int64_t>() <= static_cast<int64_t>(std::numeric_limits<V>::max());
      } else {
        fits = false;  // a negative value for an unsigned field
      }
      if (!fits) Fail(key, "integer out of range: " + j.dump());
      value = j.get<V>();
    } else if constexpr (std::is_floating_point_v<V>) {
      if (!j.is_number()) Fail(key, "expected a number, got " + j.dump());
      value = j.get<V>();
    } else if constexpr (std::is_same_v<V, std::string>) {
      if (!j.is_string()) Fail(key, "expected a string, got " + j.dump());
      value = j.get<std::string>();
    } else {
      static_assert(std::is_same_v<V, std::vector<double>>, "a field type the reader lacks");
      if (!j.is_array() || !std::all_of(j.begin(), j.end(), [](const auto& x) { return x.is_number(); }))
        Fail(key, "expected an array of numbers, got " + j.dump());
      value = j.get<std::vector<double>>();
    }
  }

  // A field added after configurations were first written: absent, it is the value every
  // older run had, so old runs and checkpoints still load.
  template <typename V>
  void Added(const char* key, V& value, const V& before) {
    if (json_.contains(key)) {
      (*this)(key, value);
    } else {
      seen_.push_back(key);
      value = before;
    }
  }

  template <typename Fields>
  void Object(const char* key, Fields&& fields) {
    Reader sub(Get(key), source_, Path(key));
    fields(sub);
    sub.Finish();
  }

  void Finish() const {
    for (const auto& [key, value] : json_.items())
      if (std::find(seen_.begin(), seen_.end(), key) == seen_.end())
        Fail(key, "unknown setting (a configuration from another version?)");
  }

 private:
  std::string Path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const nlohmann::json& Get(const char* key) {
    seen_.push_back(key);
    const auto it = json_.find(key);
    if (it == json_.end()) Fail(key, "missing");
    return *it;
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    const std::string path = key.empty() ? path_ : Path(key);
    throw ConfigError(source_ + ": " + (path.empty() ? "" : path + ": ") + what);
  }

  const nlohmann::json& json_;
  const std::string& source_;
  std::string path_;
  std::vector<std::string> seen_;
};

// The fields of each struct, once. V is Writer or Reader.
template <typename V>
void ArchitectureFields(V& v, FlowClasModelOptions& m) {
  v("channels", m.flow.channels);
  v("blocks", m.flow.blocks);
  v("subnet", m.flow.subnet);
  v("clamp", m.flow.coupling.clamp);
  v("clamp_kind", m.flow.coupling.clamp_kind);
  v("projection_channels", m.projection_channels);
  v("num_classes", m.num_classes);
  v("seed", m.flow.seed);
  v.Added("input_norm", m.input_norm, InputNorm::kLayerNorm);
}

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

// A struct to JSON and back through its field list.
template <typename S, typename Fields>
nlohmann::json WriteStruct(const S& value, Fields fields) {
  S copy = value;
  Writer w;
  fields(w, copy);
  return w.json_;
}

template <typename S, typename Fields>
S ReadStruct(const nlohmann::json& json, const std::string& source, Fields fields) {
  S value;
  Reader r(json, source, "");
  fields(r, value);
  r.Finish();
  return value;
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

nlohmann::json ArchitectureJson(const FlowClasModelOptions& model) {
  return WriteStruct(model, [](auto& v, FlowClasModelOptions& m) { ArchitectureFields(v, m); });
}

FlowClasModelOptions ArchitectureFromJson(const nlohmann::json& json, const std::string& source) {
  return ReadStruct<FlowClasModelOptions>(
      json, source, [](auto& v, FlowClasModelOptions& m) { ArchitectureFields(v, m); });
}

FlowClasModelOptions ArchitectureFromCheckpoint(const Archive& checkpoint) {
  const std::string where = checkpoint.source() + ": config.model";
  try {
    return ArchitectureFromJson(nlohmann::json::parse(checkpoint.GetString("config.model")), where);
  } catch (const nlohmann::json::exception& e) {
    throw ArchiveError(where + ": unreadable model configuration: " + e.what());
  } catch (const ConfigError& e) {
    throw ArchiveError(e.what());
  }
}

}  // namespace flowclas::train
