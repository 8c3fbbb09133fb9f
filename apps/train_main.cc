// flowclas_train: trains FlowCLAS on frozen encoder features with Outlier Exposure.
//
//   flowclas_train                                  # synthetic scenes, built-in encoder, minutes
//   flowclas_train --preset=cityscapes --data=cityscapes:DIR --outliers=coco:DIR
//                  --encoder=espnetv2_s2.0_cityscapes                 (one command line)
//   flowclas_train --resume=runs/latest             # continues bit-for-bit, its own settings
//   mpirun -np 2 flowclas_train ...                 # data parallel: --batch is the global batch
//
// Every hyperparameter of the method is a flag whose default is the official value. A preset
// (train/presets.h) changes the settings of the flags not given on the command line; with no
// flags the "synthetic" preset applies: a short, small run that finishes in minutes on 2 cores.
// Each flag sets the settings the flag table gives it (train/run_flags.h), which also says what
// --resume allows and names the flag of a setting that Validate (train/run_config.h) refuses.
// This file turns the flags into a train::RunConfig and hands it to train::TrainingRun.

#include <gflags/gflags.h>

#include <atomic>
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <optional>
#include <set>

#include "apps/app_main.h"
#include "apps/progress.h"
#include "dist/process_group.h"
#include "graph/enum_names.h"
#include "graph/parallel.h"
#include "layers/named_flows.h"
#include "model_io/run_folder.h"
#include "train/mode_spec.h"
#include "train/presets.h"
#include "train/run_flags.h"
#include "train/training_run.h"

namespace flowclas::apps {
namespace {

using train::OnResume;
using train::RunFlag;

// A setting's value as a flag's text: 8, 2e-05, none.
std::string FlagText(const nlohmann::json& value) {
  return value.is_string() ? value.get<std::string>() : value.dump();
}

// "--steps, --epochs and --threads": the flags with resume policy `policy` (--resume aside).
std::string FlagList(OnResume policy) {
  std::vector<std::string> names;
  for (const RunFlag& f : train::RunFlags())
    if (f.on_resume == policy && f.name != "resume") names.push_back("--" + f.name);
  std::string list;
  for (size_t i = 0; i < names.size(); ++i)
    list += (i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + names[i];
  return list;
}

// What a command line with --resume may hold beside it.
std::string ResumeAllows() {
  return "of the run's settings only " + FlagList(OnResume::kMayChange) +
         " may change; this invocation's " + FlagList(OnResume::kInvocation) + " are free";
}

std::string ResumeHelp() {
  return "run folder (or its checkpoint.bin) to continue with its saved settings; " +
         ResumeAllows();
}

// The preset table for --help: each preset's name and reason, then what it sets, as flags where
// a flag sets the setting, wrapped to fit 100 columns.
std::string PresetHelp() {
  std::string help =
      "the settings of a kind of run, over the official ones (the defaults); flags given win "
      "over both; empty: synthetic when --data is synthetic, else custom:";
  for (const train::Preset& p : train::Presets()) {
    help += "\n      " + p.name + ": " + p.why;
    std::vector<std::string> words;
    for (const train::Setting& s : p.settings) {
      const RunFlag* flag = train::FlagFor(s.path);
      words.push_back((flag ? "--" + flag->name : s.path) + "=" + FlagText(s.value));
    }
    if (p.head_warmup > 0)
      words.push_back("--head_warmup=" + std::to_string(p.head_warmup) +
                      " (at most a quarter of the steps; none for a mode without heads)");
    std::string line;
    for (const std::string& w : words) {
      if (!line.empty() && line.size() + w.size() > 88) {
        help += "\n        " + line;
        line.clear();
      }
      line += (line.empty() ? "" : " ") + w;
    }
    if (!line.empty()) help += "\n        " + line;
  }
  return help + "\n   ";
}

}  // namespace
}  // namespace flowclas::apps

// --help's lines for --preset and --resume come from their tables (train/presets.h,
// train/run_flags.h).
static const std::string kPresetHelp = flowclas::apps::PresetHelp();
static const std::string kResumeHelp = flowclas::apps::ResumeHelp();
DEFINE_string(preset, "", kPresetHelp.c_str());
// Data
DEFINE_string(data, "synthetic:train",
              "anomaly-free training set spec (e.g. cityscapes:DIR, camvid:DIR)");
DEFINE_string(outliers, "synthetic", "outlier bank spec for Outlier Exposure (e.g. coco:DIR)");
DEFINE_string(
    encoder, "builtin",
    "frozen encoder: builtin, a committed name, onnx:DESC.json, or "
    "dinov2:MODEL:WEIGHTS[,rein=REIN.pth][,tap=...] (the paper's ViT, encoders/dinov2_encoder.h)");
DEFINE_int32(crop_height, 512, "training crop height [official 512]");
DEFINE_int32(crop_width, 1024, "training crop width [official 1024]");
DEFINE_int32(batch, 16, "mix images per step (as many outlier images join them) [official 16]");
DEFINE_int32(loader_threads, 1, "data/encoder worker threads (0: in the training thread)");
DEFINE_int32(threads, 0, "compute threads for the model (0: all cores)");
DEFINE_string(precision, "f32",
              "the convolutions' products: f32 | bf16 (bf16 inputs, f32 accumulation, f32 master "
              "weights) where the CPU has AVX512-BF16, f32 elsewhere (the start line says which)");
DEFINE_uint64(seed, 0, "seed of the data order, mixing, initial weights and sampling");
// Model
static const std::string kFlowHelp =
    "the flow: a flow spec or a named flow; empty: the official flow of --blocks, --subnet, "
    "--clamp and --clamp_kind (which a spec sets itself: giving one of them with --flow is an "
    "error, unless the flow is a named one that takes them, such as glow)\n" +
    flowclas::FlowSpecHelp();
DEFINE_string(flow, "", kFlowHelp.c_str());
DEFINE_int32(blocks, 16, "flow blocks L [official 16]");
DEFINE_string(subnet, "residual", "coupling subnet: residual [official] | simple");
DEFINE_double(clamp, 2.0, "soft clamp c of the coupling's log-scale [official 2]");
DEFINE_string(clamp_kind, "tanh", "tanh: c tanh(s) [official] | tanh_scaled: c tanh(s/c)");
DEFINE_string(input_norm, "layernorm",
              "before the flow: layernorm, per token across channels "
              "[official] | none (keeps each token's mean and spread over channels; for features "
              "whose channels are different statistics, like the built-in encoder's)");
DEFINE_int32(proj_dim, 128, "projection head channels C' [official 128]; 0 = none");
DEFINE_int32(num_classes, 0, "segmentation classes K; 0 = the training set's");
DEFINE_bool(invertible_backward, false, "memory mode: the flow's backward rebuilds activations by "
            "inversion instead of storing them (same gradients, about one more forward pass)");
// Objective
// The modes' names come from the mode table (train/mode_spec.h), the official one first.
static const std::string kModeHelp =
    "objective (paper Table 5, and k_plus_1_seg_cl: full with the outliers as class K+1; "
    "train/mode_spec.h): " +
    flowclas::EnumNameList<flowclas::train::ObjectiveMode>() + " [official: full]";
DEFINE_string(mode, "full", kModeHelp.c_str());
DEFINE_double(alpha, 1e-6, "weight of the NLL term [official 1e-6]");
DEFINE_double(tau, 0.13, "InfoNCE temperature [official Cityscapes 0.13, ALLO 0.10]");
DEFINE_int32(max_views, 512, "cap on the contrastive set size N [official 512]");
DEFINE_double(ce_weight, 0.5, "cross-entropy weight [official 0.5; paper 1]");
DEFINE_double(lovasz_weight, 0.5, "Lovasz-Softmax weight [official 0.5; paper 1]");
DEFINE_int64(seg_fade_start, 0,
             "step from which the CE and Lovasz weights fall along a cosine "
             "to 0 at the last step, leaving the late steps to L_ml and L_con; 0 = no fade "
             "[official 0]");
DEFINE_string(lovasz_norm, "classes", "classes: sum / K [official] | present: mean over present");
DEFINE_string(nll, "official",
              "official: image log-det x inlier fraction | exact: masked per-pixel");
// Optimisation
DEFINE_double(lr, 1e-6, "max learning rate of the one-cycle schedule [official 1e-6]");
DEFINE_int64(steps, 0, "training steps; 0 = --epochs x steps per epoch");
DEFINE_int32(epochs, 600, "epochs when --steps is 0 [official 600]");
DEFINE_double(warmup, 0.3, "warm-up fraction of the steps [official 0.3]");
DEFINE_double(weight_decay, 1e-5, "AdamW decay on the heads' weights and mu, log sigma [official]");
DEFINE_double(clip_norm, 0, "global gradient-norm clip; 0 = off [official]");
DEFINE_double(head_lr_scale, 1,
              "the heads' learning rate as a multiple of --lr (the flow's) "
              "[official 1]");
DEFINE_int64(head_warmup, 0,
             "steps at the start in which only the projection and segmentation heads learn, on "
             "the frozen flow (the identity at step 0); part of --steps [official 0]");
// Run
DEFINE_string(run_dir, "", "run folder; empty: a new runs/<date>-<time>-<preset>");
DEFINE_string(runs_root, "runs", "where new run folders go");
DEFINE_string(resume, "", kResumeHelp.c_str());
DEFINE_int32(checkpoint_every, 200, "steps between checkpoints (and one at the end)");
DEFINE_int64(stop_after, 0, "stop with a checkpoint after this many steps of this invocation "
             "(as an interruption would; continue with --resume); 0 = run to the end");
DEFINE_int32(log_every, 10, "steps between log lines when not on a terminal");
DEFINE_int64(diagnose_every, 0, "steps between per-term gradient diagnostics in log.jsonl (each "
             "term's gradient norm on the flow and the heads, their cosines, the contrastive set "
             "sizes; one extra backward per term on those steps); 0 = off");
DEFINE_int64(check_sync_every, 100, "under mpirun: steps between checks that every rank holds the "
             "same parameters (a checksum); 0 = never");
DEFINE_double(bucket_mib, 16, "under mpirun: MiB of gradients per allreduce bucket (summed while "
              "the backward runs, train/gradient_reducer.h)");

namespace flowclas::apps {
namespace {

std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted = true; }

// The --help groups: the flag table's topics, in its order.
AppInfo Info() {
  AppInfo info{"flowclas_train",
               "trains FlowCLAS on frozen encoder features with Outlier Exposure; every flag's "
               "default is the official value",
               {}};
  for (const RunFlag& f : train::RunFlags()) {
    if (info.groups.empty() || info.groups.back().topic != f.topic)
      info.groups.push_back({f.topic, {}});
    info.groups.back().flags.push_back(f.name);
  }
  return info;
}

gflags::CommandLineFlagInfo Flag(const std::string& name) {
  return gflags::GetCommandLineFlagInfoOrDie(name.c_str());
}

// A flag's value as config.json holds its setting, by the flag's type.
nlohmann::json FlagJson(const gflags::CommandLineFlagInfo& f) {
  const char* v = f.current_value.c_str();
  if (f.type == "bool") return f.current_value == "true";
  if (f.type == "int32" || f.type == "int64") return std::strtoll(v, nullptr, 10);
  if (f.type == "uint64") return std::strtoull(v, nullptr, 10);
  if (f.type == "double") return std::strtod(v, nullptr);
  return f.current_value;
}

// Every flag's value (its default where not given) at the settings it sets.
void SetFromFlags(train::RunConfig* config, train::Resolution* resolution) {
  for (const RunFlag& flag : train::RunFlags()) {
    const gflags::CommandLineFlagInfo f = Flag(flag.name);
    for (const std::string& path : flag.paths)
      train::SetRunSetting(path, FlagJson(f), config, resolution, "--" + flag.name);
  }
}

// The settings whose flags stand over a preset: those given on the command line; on resume,
// every flag's (each holds the saved run's value or a given one).
std::set<std::string> StandingSettings(bool resuming) {
  std::set<std::string> paths;
  for (const RunFlag& flag : train::RunFlags())
    if (resuming || !Flag(flag.name).is_default) paths.insert(flag.paths.begin(), flag.paths.end());
  return paths;
}

// The settings a preset set, shown as their flags' values: the run's record of its flags
// (config.json's "command") holds them, and --resume reads them back from it.
void ShowInFlags(const std::vector<train::Setting>& settings) {
  for (const train::Setting& s : settings)
    if (const RunFlag* flag = train::FlagFor(s.path))
      gflags::SetCommandLineOptionWithMode(flag->name.c_str(), FlagText(s.value).c_str(),
                                           gflags::SET_FLAG_IF_DEFAULT);
}

// Every flag of this binary with its value: the record of how a run was started.
nlohmann::json FlagValues() {
  nlohmann::json flags = nlohmann::json::object();
  for (const std::string& name : OwnFlags()) flags[name] = Flag(name).current_value;
  return flags;
}

// train::Validate, naming the flag of the setting at fault.
void ValidateFlags(const train::RunConfig& config, const train::ValidateOptions& options) {
  try {
    train::Validate(config, options);
  } catch (const train::InvalidSetting& e) {
    const RunFlag* flag = train::FlagFor(e.path());
    if (!flag) throw;
    throw std::invalid_argument("--" + flag->name + " (" + e.path() + "): " + e.problem());
  }
}

// The flags about this invocation that set no setting of the run.
void CheckInvocationFlags() {
  if (!(FLAGS_bucket_mib > 0))
    throw std::invalid_argument("--bucket_mib: must be > 0, got " +
                                Flag("bucket_mib").current_value);
  if (FLAGS_stop_after < 0)
    throw std::invalid_argument("--stop_after: must be >= 0, got " +
                                std::to_string(FLAGS_stop_after));
}

// --flow with --blocks, --subnet, --clamp or --clamp_kind on the command line: the spec gives its
// own, unless it is a named flow that takes them from those flags (glow). A preset's values and
// a resumed run's saved flags do not count: this runs before either is applied.
void CheckFlowFlags() {
  if (Flag("flow").is_default) return;
  const NamedFlow* named = FindNamedFlow(FLAGS_flow);
  if (named && named->takes_defaults) return;
  for (const char* name : {"blocks", "subnet", "clamp", "clamp_kind"})
    if (!Flag(name).is_default)
      throw std::invalid_argument(
          "--flow=" + FLAGS_flow + " and --" + name + "=" + Flag(name).current_value +
          " both given: a flow spec sets its layers' options itself (give them in the spec; the "
          "named flows official and glow take --" +
          name + ")");
}

// The flow spec in its canonical form (every option written out, a named flow expanded with
// the model's blocks, subnet and clamp): what config.json and the checkpoint record.
void CanonicaliseFlow(FlowOptions* flow) {
  if (!flow->spec.empty())
    flow->spec =
        FlowSpecText(ResolveFlowSpec(flow->spec, {flow->blocks, flow->subnet, flow->coupling}));
}

// The convolutions' precision (graph/ops/conv2d.h). bf16 means "bf16 where this CPU has bf16
// kernels": elsewhere the run goes on in f32 and says so (the start line prints what runs).
void ApplyPrecision(ConvPrecision precision) {
  if (precision == ConvPrecision::kBf16 && !Bf16ConvolutionsSupported()) {
    std::cerr << "flowclas_train: --precision=bf16: no bf16 convolutions on this machine (oneDNN "
                 "and a CPU with AVX512-BF16 needed); they run in f32\n";
    return;
  }
  SetConvPrecision(precision);
}

// The preset `name` names; `where` says where the name came from in an error.
const train::Preset& PresetNamed(const std::string& name, const std::string& where) {
  try {
    return train::FindPreset(name);
  } catch (const train::ConfigError& e) {
    throw std::invalid_argument(where + ": " + e.what());
  }
}

// A new run's preset: --preset, or synthetic for synthetic data and custom for any other.
const train::Preset& ChosenPreset() {
  std::string name = FLAGS_preset;
  if (name.empty()) name = FLAGS_data.rfind("synthetic", 0) == 0 ? "synthetic" : "custom";
  return PresetNamed(name, "--preset");
}

// --resume: the run's saved flags stand in for every flag not given now, except this
// invocation's; a given flag of the run's fixed settings must agree with the run. A flag outside
// the table (one every binary has, such as --max_image_megapixels) counts as fixed.
void AdoptSavedFlags(const std::string& run_dir) {
  const std::string path = model_io::RunFolder(run_dir).config();
  const nlohmann::json record = model_io::ReadJsonFile(path);
  if (!record.contains("command") || !record["command"].contains("flags"))
    throw std::invalid_argument(path + ": holds no flags of the command that started the run");
  for (const auto& [name, value] : record["command"]["flags"].items()) {
    gflags::CommandLineFlagInfo now;
    if (!gflags::GetCommandLineFlagInfo(name.c_str(), &now) || !value.is_string())
      throw std::invalid_argument(path + ": unknown flag '" + name + "' in the saved command");
    const std::string was = value.get<std::string>();
    const RunFlag* flag = train::FindRunFlag(name);
    const OnResume policy = flag ? flag->on_resume : OnResume::kFixed;
    if (!now.is_default && policy == OnResume::kFixed && now.current_value != was)
      throw std::invalid_argument("--" + name + "=" + now.current_value +
                                  " disagrees with the run in " + run_dir + " (--" + name + "=" +
                                  was + "); with --resume " + ResumeAllows());
    if (now.is_default && policy != OnResume::kInvocation)
      gflags::SetCommandLineOption(name.c_str(), was.c_str());
  }
}

// What an invocation trains: its configuration (resolved and checked), inputs and the record of
// its flags.
struct Setup {
  train::RunConfig config;
  train::RunInputs inputs;
  nlohmann::json command;
};

// The official settings, the preset's over them and the standing flags' over both, resolved with
// the inputs and checked (first what the flags give, before the inputs open).
Setup Configure(const train::Preset& preset, bool resuming, int ranks) {
  const std::set<std::string> standing = StandingSettings(resuming);
  Setup s{train::OfficialRunConfig(), {}, {}};
  train::Resolution resolution;
  SetFromFlags(&s.config, &resolution);
  ShowInFlags(train::ApplyPreset(preset, standing, &s.config, &resolution));
  ValidateFlags(s.config, {.resolved = false});
  CanonicaliseFlow(&s.config.trainer.model.flow);
  if (s.config.threads > 0) SetNumThreads(s.config.threads);
  ApplyPrecision(s.config.precision);
  s.inputs = train::OpenRunInputs(s.config.data);
  train::ResolveRunConfig(&s.config, s.inputs, resolution);
  ShowInFlags(train::ApplyResolvedPreset(preset, standing, &s.config));
  ValidateFlags(s.config, {.ranks = ranks});
  s.command = {{"flags", FlagValues()}};
  return s;
}

struct RunPaths {
  std::string run_dir;      // where this invocation writes
  std::string resume_from;  // the checkpoint to continue; empty for a new run
};

// Rank 0 makes (or finds) the run folder; every rank then uses that one.
RunPaths ResolvePaths(const std::string& preset, const dist::ProcessGroup& world) {
  RunPaths p;
  p.run_dir = FLAGS_run_dir;
  if (!FLAGS_resume.empty()) {
    const model_io::RunFolder resumed = model_io::RunFolder::Of(FLAGS_resume);
    p.resume_from = resumed.checkpoint();
    if (p.run_dir.empty()) p.run_dir = resumed.dir();
  }
  if (world.is_root())
    p.run_dir = model_io::RunFolder::Create(p.run_dir, FLAGS_runs_root, preset).dir();
  world.Broadcast(&p.run_dir);
  return p;
}

// The resumed configuration may differ from the saved one only in what may change mid-run.
void CheckResumable(const train::RunConfig& saved, const train::RunConfig& config,
                    const std::string& run_dir) {
  const std::vector<std::string> changed = train::ChangedOnResume(saved, config);
  if (changed.empty()) return;
  std::string list;
  for (const std::string& c : changed) list += (list.empty() ? "" : ", ") + c;
  throw std::invalid_argument(model_io::RunFolder(run_dir).config() + ": resuming would change " +
                              list + " (the data, encoder or flags differ from the run's)");
}

void PrintStart(const train::TrainingRun& run, const train::RunInputs& in, int ranks) {
  const train::RunConfig& c = run.config();
  std::cerr << "flowclas_train: " << in.inliers->Describe() << "; outliers " << c.data.outliers
            << "; encoder " << in.encoder->name() << " (C = " << in.encoder->channels()
            << ", stride " << in.encoder->stride() << "); " << c.trainer.schedule.total_steps
            << " steps of batch " << c.data.loader.batch_size << "; mode " << NameOf(c.trainer.mode)
            << "; run folder " << run.run_dir() << "\n";
  // What the flow's 3x3 subnet convolutions run on (the precision, and oneDNN's kernel name).
  const int64_t half = in.encoder->channels() / 2, stride = in.encoder->stride();
  std::cerr << "flowclas_train: convolutions in " << NameOf(ActiveConvPrecision()) << ", 3x3 on "
            << ConvImplementation(half, half, 3, c.data.loader.mix.height / stride,
                                  c.data.loader.mix.width / stride)
            << "\n";
  if (ranks > 1)
    std::cerr << "flowclas_train: data parallel over " << ranks << " ranks, "
              << c.data.loader.batch_size / ranks << " images each per step\n";
}

// Trains `run` to its end, or until an interruption or --stop_after; rank 0 alone speaks (and
// writes, train/training_run.h).
int Train(train::TrainingRun& run, const train::RunInputs& inputs,
          const dist::ProcessGroup& world) {
  const bool speaker = world.is_root();
  if (speaker) PrintStart(run, inputs, world.size());
  const int64_t first_step = run.trainer().step();
  Progress progress(first_step, run.config().trainer.schedule.total_steps, run.config().log_every);
  const bool complete = run.Train(
      {.on_step =
           [&](const train::StepReport& r) {
             if (!speaker) return;
             const HybridResult<float>& e = r.terms;
             progress.Update(r.step, {{"loss", e.total}, {"ml", e.ml}, {"con", e.con}, {"ce", e.ce},
                                      {"lov", e.lovasz}, {"lr", r.lr}});
           },
       .should_stop =
           [&] {
             return g_interrupted ||
                    (FLAGS_stop_after > 0 && run.trainer().step() - first_step >= FLAGS_stop_after);
           }});
  if (!speaker) return 0;
  progress.Finish();
  if (!complete) {
    std::cerr << "flowclas_train: " << (g_interrupted ? "interrupted" : "stopped") << " at step "
              << run.trainer().step() << "; checkpoint written to " << run.checkpoint_path()
              << " (continue with --resume=" << run.run_dir() << ")\n";
    return 0;
  }
  if (run.trainer().skipped_contrastive_steps() > 0)
    std::cerr << "flowclas_train: " << run.trainer().skipped_contrastive_steps()
              << " steps had no contrastive pairs (N = 0)\n";
  std::cerr << "flowclas_train: done; checkpoint " << run.checkpoint_path() << "\n";
  std::cout << run.run_dir() << "\n";
  return 0;
}

int Run(const dist::ProcessGroup& world) {
  // Ctrl-C / SIGTERM at any moment from here on stops the run after its current step (the first,
  // when it comes during start-up) with a checkpoint.
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // A resumed run takes its saved flags and preset (the saved configuration, read once here, is
  // compared with the resolved one below).
  std::optional<train::RunConfig> saved;
  std::string resumed_dir;
  CheckFlowFlags();
  if (!FLAGS_resume.empty()) {
    resumed_dir = model_io::RunFolder::Of(FLAGS_resume).dir();
    AdoptSavedFlags(resumed_dir);
    saved = train::LoadRunConfig(resumed_dir);
  }
  CheckInvocationFlags();
  const train::Preset& preset =
      saved ? PresetNamed(saved->preset, model_io::RunFolder(resumed_dir).config() + ": preset")
            : ChosenPreset();
  const Setup setup = Configure(preset, saved.has_value(), world.size());
  const RunPaths paths = ResolvePaths(setup.config.preset, world);
  if (saved) CheckResumable(*saved, setup.config, resumed_dir);
  train::TrainingRun run(
      setup.config, setup.inputs, paths.run_dir, paths.resume_from, setup.command,
      {.group = &world,
       .check_sync_every = FLAGS_check_sync_every,
       .bucket_floats = static_cast<int64_t>(FLAGS_bucket_mib * (1 << 20) / sizeof(float))});
  return Train(run, setup.inputs, world);
}

}  // namespace
}  // namespace flowclas::apps

int main(int argc, char** argv) {
  return flowclas::apps::AppMain(argc, argv, flowclas::apps::Info(), [] {
    const flowclas::dist::ProcessGroup& world = flowclas::dist::ProcessGroup::World();
    return world.RunOrAbort("flowclas_train", [&] { return flowclas::apps::Run(world); });
  });
}
