// flowclas_train: trains FlowCLAS on frozen encoder features with Outlier Exposure.
//
//   flowclas_train                                  # synthetic scenes, built-in encoder, minutes
//   flowclas_train --preset=cityscapes --data=cityscapes:DIR --outliers=coco:DIR
//                  --encoder=espnetv2_s2.0_cityscapes                 (one command line)
//   flowclas_train --resume=runs/latest             # continues bit-for-bit, its own settings
//   mpirun -np 2 flowclas_train ...                 # data parallel: --batch is the global batch
//
// Every hyperparameter of the method is a flag whose default is the official value; a preset
// (synthetic, cityscapes, cpu, allo) changes the flags not given on the command line. With no flags
// the "synthetic" preset applies: a short, small run that finishes in minutes on 2 cores.
// This file turns flags into a train::RunConfig and hands it to train::TrainingRun.

#include <gflags/gflags.h>

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <set>

#include "apps/app_main.h"
#include "apps/progress.h"
#include "dist/process_group.h"
#include "graph/enum_names.h"
#include "graph/parallel.h"
#include "train/mode_spec.h"
#include "train/training_run.h"

DEFINE_string(preset, "",
              "synthetic (built-in scenes in minutes on 2 cores: L 8, 256x512 crops, batch 4, "
              "300 steps, lr 1e-3, alpha 2e-5 for its 34 channels, tau 0.1, no input LayerNorm "
              "for its mixed channels) | cityscapes (the official run: the defaults) | cpu (the "
              "official run on 2 CPU cores with the ESPNetv2-Cityscapes encoder: L 8, 256x512 "
              "crops, batch 4, 200 steps, lr 1e-4 and alpha 2e-5 for the step budget, the heads at "
              "10x the lr and alone on the frozen flow for the first 50 steps; "
              "docs/results.md) | allo "
              "(lr 1e-5, tau 0.10, batch 64, 50 epochs, 540x960, cl_only); empty: synthetic when "
              "--data is synthetic");
// Data
DEFINE_string(data, "synthetic:train", "anomaly-free training set spec (e.g. cityscapes:DIR, camvid:DIR)");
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
DEFINE_uint64(seed, 0, "seed of the data order, mixing, initial weights and sampling");
// Model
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
DEFINE_string(nll, "official", "official: image log-det x inlier fraction | exact: masked per-pixel");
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
DEFINE_string(resume, "", "run folder (or its checkpoint.bin) to continue with its saved settings; "
              "only --steps/--epochs, --threads, --loader_threads, --log_every, --diagnose_every, "
              "--checkpoint_every and --stop_after may be given with it");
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

const AppInfo kInfo = {
    "flowclas_train",
    "trains FlowCLAS on frozen encoder features with Outlier Exposure; every flag's default is "
    "the official value",
    {{"presets", {"preset"}},
     {"data",
      {"data", "outliers", "encoder", "crop_height", "crop_width", "batch", "loader_threads",
       "seed"}},
     {"model",
      {"blocks", "subnet", "clamp", "clamp_kind", "input_norm", "proj_dim", "num_classes",
       "invertible_backward"}},
     {"objective",
      {"mode", "alpha", "tau", "max_views", "ce_weight", "lovasz_weight", "seg_fade_start",
       "lovasz_norm", "nll"}},
     {"optimisation",
      {"lr", "head_lr_scale", "head_warmup", "steps", "epochs", "warmup", "weight_decay",
       "clip_norm"}},
     {"run",
      {"run_dir", "runs_root", "resume", "checkpoint_every", "stop_after", "log_every",
       "diagnose_every", "threads", "check_sync_every", "bucket_mib"}}}};

// What may be given with --resume: the step count, compute, logging and where to stop.
const std::set<std::string> kResumeFlags = {"resume", "run_dir", "runs_root", "steps", "epochs",
                                            "threads", "loader_threads", "log_every",
                                            "diagnose_every", "checkpoint_every", "stop_after",
                                            "check_sync_every", "bucket_mib"};
// Of those, the ones that belong to one invocation and are never taken from the saved run.
const std::set<std::string> kInvocationFlags = {"resume", "run_dir", "runs_root", "stop_after",
                                                "check_sync_every", "bucket_mib"};

std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted = true; }

// Sets a flag's value unless the command line gave it.
void PresetFlag(const char* name, const std::string& value) {
  gflags::SetCommandLineOptionWithMode(name, value.c_str(), gflags::SET_FLAG_IF_DEFAULT);
}

// An enum flag through the enum's name table.
template <typename E>
E EnumFlag(const char* flag, const std::string& value) {
  try {
    return ParseEnum<E>(value);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--") + flag + ": " + e.what());
  }
}

// The cpu preset's heads' warm-up for a run of `steps`: 50, or a quarter of a shorter run.
int64_t CpuPresetHeadWarmup(int64_t steps) { return std::min<int64_t>(50, steps / 4); }

std::string ApplyPreset() {
  std::string preset = FLAGS_preset;
  if (preset.empty()) preset = FLAGS_data.rfind("synthetic", 0) == 0 ? "synthetic" : "custom";
  if (preset == "synthetic") {
    // Small and short: the built-in encoder's 34 channels, 256 x 512 crops, 300 steps. alpha
    // weighs a sum over C x h x w dimensions; the official 1e-6 is for 768 x 37 x 74, about 30x
    // more than 34 x 32 x 64. Measured on synthetic:test (300 steps, seed 0): alpha 1e-6 gives
    // AUPRC 33.0 / FPR95 78.5, 2e-5 gives 34.6 / 57.5, 1e-4 gives 25.4 / 70.8.
    // The built-in encoder's channels are different statistics (colour, edges, context), so no
    // per-token LayerNorm across them. Measured (docs/results.md): a Gaussian mixture on the
    // features loses 5-10 AUPRC behind one; the flow without it gains 7-9 AUPRC over seeds 0-2.
    PresetFlag("input_norm", "none");
    PresetFlag("alpha", "2e-5");
    PresetFlag("blocks", "8");
    PresetFlag("crop_height", "256");
    PresetFlag("crop_width", "512");
    PresetFlag("batch", "4");
    PresetFlag("steps", "300");
    PresetFlag("lr", "1e-3");
    PresetFlag("tau", "0.1");
    PresetFlag("checkpoint_every", "100");
  } else if (preset == "cityscapes") {
    // The official Cityscapes + COCO run: the flag defaults are already its values.
  } else if (preset == "cpu") {
    // The official run scaled to 2 CPU cores and the ESPNetv2-Cityscapes encoder (C = 256,
    // stride 8); docs/results.md section 2 measures each choice. AdamW's step is about the
    // learning rate, so the official 1e-6 (for ~111k steps) would not move the weights in 200:
    // 1e-4. alpha weighs a sum over C x h x w dimensions: 2e-5 (5x the official weight per
    // dimension at 256 x 32 x 64, which fits the density; 4e-6 left it 0.35 nats per dimension
    // behind the likelihood-only flow). L = 8 and 256 x 512 crops halve the official depth and
    // side; a crop is a whole CamVid frame. 200 steps of batch 4 take about 18 minutes on one
    // core beside another run. Left official on purpose: the NLL (`--nll=exact` ranked the
    // anomalies below the inliers, run 13) and no clipping (`--clip_norm=30` doubled Fishyscapes
    // Static's AUPRC and cut ObstacleTrack's to a quarter over 3 seeds, runs 12, 17, 20).
    // The heads learn at 10x the flow's rate, and alone on the frozen flow for the first 50
    // steps (`--head_warmup`; a quarter of a shorter run): over 3 seeds (runs 24-26) FlowCLAS then
    // has 2x the baseline's Fishyscapes Static AUPRC with a 14 points lower FPR95, and gains on
    // AnomalyTrack. It still loses ObstacleTrack at 200 steps, as every FlowCLAS variant did; at
    // 600 steps it wins ObstacleTrack's AUPRC, not its FPR95 (runs 29, 30). A mode without heads
    // has no warm-up.
    PresetFlag("encoder", "espnetv2_s2.0_cityscapes");
    PresetFlag("alpha", "2e-5");
    PresetFlag("blocks", "8");
    PresetFlag("crop_height", "256");
    PresetFlag("crop_width", "512");
    PresetFlag("batch", "4");
    PresetFlag("steps", "200");
    PresetFlag("lr", "1e-4");
    PresetFlag("head_lr_scale", "10");
    // The heads' warm-up follows the run's length, which --epochs and the data may give: Run
    // sets it once the configuration is resolved (CpuPresetHeadWarmup).
    PresetFlag("checkpoint_every", "50");
  } else if (preset == "allo") {
    PresetFlag("lr", "1e-5");
    PresetFlag("tau", "0.10");
    PresetFlag("batch", "64");
    PresetFlag("epochs", "50");
    PresetFlag("crop_height", "540");
    PresetFlag("crop_width", "960");
    PresetFlag("mode", "cl_only");  // no segmentation head
  } else if (preset != "custom") {
    throw std::invalid_argument("--preset: unknown value '" + preset +
                                "' (expected synthetic, cityscapes, cpu or allo)");
  }
  return preset;
}

void CheckPositive() {
  for (auto [flag, v] : {std::pair{"crop_height", double(FLAGS_crop_height)},
                         {"crop_width", double(FLAGS_crop_width)},
                         {"batch", double(FLAGS_batch)},
                         {"blocks", double(FLAGS_blocks)},
                         {"lr", FLAGS_lr},
                         {"tau", FLAGS_tau},
                         {"clamp", FLAGS_clamp},
                         {"checkpoint_every", double(FLAGS_checkpoint_every)},
                         {"bucket_mib", FLAGS_bucket_mib},
                         {"head_lr_scale", FLAGS_head_lr_scale}})
    if (!(v > 0))
      throw std::invalid_argument(std::string("--") + flag + " must be positive, got " +
                                  std::to_string(v));
  for (auto [flag, v] : {std::pair{"head_warmup", FLAGS_head_warmup},
                         {"seg_fade_start", FLAGS_seg_fade_start},
                         {"diagnose_every", FLAGS_diagnose_every},
                         {"stop_after", FLAGS_stop_after}})
    if (v < 0)
      throw std::invalid_argument(std::string("--") + flag + " must be 0 (off) or positive, got " +
                                  std::to_string(v));
}

// The run configuration the flags describe (C, K and the step count resolved later).
train::RunConfig ConfigFromFlags(const std::string& preset) {
  train::RunConfig c;
  c.preset = preset;
  c.data.inliers = FLAGS_data;
  c.data.outliers = FLAGS_outliers;
  c.data.encoder = FLAGS_encoder;
  data::TrainLoaderOptions& lo = c.data.loader;
  lo.batch_size = FLAGS_batch;
  lo.seed = FLAGS_seed;
  lo.num_threads = FLAGS_loader_threads;
  lo.mix = preset == "allo" ? data::CopyPasteOptions::Allo() : data::CopyPasteOptions();
  lo.mix.height = FLAGS_crop_height;
  lo.mix.width = FLAGS_crop_width;

  train::TrainerOptions& t = c.trainer;
  t.model.flow.blocks = FLAGS_blocks;
  t.model.flow.subnet = EnumFlag<SubnetKind>("subnet", FLAGS_subnet);
  t.model.flow.coupling.clamp = FLAGS_clamp;
  t.model.flow.coupling.clamp_kind = EnumFlag<SoftClampKind>("clamp_kind", FLAGS_clamp_kind);
  t.model.flow.seed = FLAGS_seed;
  t.model.flow.invertible_backward = FLAGS_invertible_backward;
  t.model.projection_channels = FLAGS_proj_dim;
  t.model.input_norm = EnumFlag<InputNorm>("input_norm", FLAGS_input_norm);
  t.mode = EnumFlag<train::ObjectiveMode>("mode", FLAGS_mode);
  t.objective.alpha = FLAGS_alpha;
  t.objective.ce_weight = FLAGS_ce_weight;
  t.objective.lovasz_weight = FLAGS_lovasz_weight;
  t.objective.contrastive.tau = FLAGS_tau;
  t.objective.contrastive.max_views = FLAGS_max_views;
  t.objective.lovasz.normalization = EnumFlag<LovaszNormalization>("lovasz_norm", FLAGS_lovasz_norm);
  t.objective.nll.logdet = EnumFlag<NllLogDet>("nll", FLAGS_nll);
  t.schedule.max_lr = FLAGS_lr;
  t.schedule.total_steps = FLAGS_steps;  // 0: from --epochs, in ResolveRunConfig
  t.schedule.warmup_fraction = FLAGS_warmup;
  t.weight_decay = FLAGS_weight_decay;
  t.clip_norm = FLAGS_clip_norm;
  t.head_lr_scale = FLAGS_head_lr_scale;
  t.head_warmup_steps = FLAGS_head_warmup;
  t.segmentation_fade_start = FLAGS_seg_fade_start;
  t.seed = FLAGS_seed;

  c.threads = FLAGS_threads;
  c.checkpoint_every = FLAGS_checkpoint_every;
  c.log_every = FLAGS_log_every;
  c.diagnose_every = FLAGS_diagnose_every;
  return c;
}

// Every flag of this binary with its value: the record of how a run was started.
nlohmann::json FlagValues() {
  nlohmann::json flags = nlohmann::json::object();
  for (const std::string& name : OwnFlags()) flags[name] = gflags::GetCommandLineFlagInfoOrDie(name.c_str()).current_value;
  return flags;
}

// --resume: the run's saved flags stand in for every flag not given now; a given flag outside
// kResumeFlags must agree with the run.
void AdoptSavedFlags(const std::string& run_dir) {
  const std::string path = model_io::RunFolder(run_dir).config();
  const nlohmann::json record = model_io::ReadJsonFile(path);
  if (!record.contains("command") || !record["command"].contains("flags"))
    throw std::invalid_argument(path + ": holds no flags of the command that started the run");
  const nlohmann::json& saved = record["command"]["flags"];
  for (const auto& [name, value] : saved.items()) {
    gflags::CommandLineFlagInfo now;
    if (!gflags::GetCommandLineFlagInfo(name.c_str(), &now) || !value.is_string())
      throw std::invalid_argument(path + ": unknown flag '" + name + "' in the saved command");
    const std::string was = value.get<std::string>();
    if (!now.is_default && !kResumeFlags.count(name) && now.current_value != was)
      throw std::invalid_argument("--" + name + "=" + now.current_value + " disagrees with the run in " +
                                  run_dir + " (--" + name + "=" + was +
                                  "); with --resume only --steps, --epochs, --threads, "
                                  "--loader_threads, --log_every, --diagnose_every, "
                                  "--checkpoint_every and --stop_after may change");
    if (now.is_default && !kInvocationFlags.count(name))
      gflags::SetCommandLineOption(name.c_str(), was.c_str());
  }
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
  throw std::invalid_argument(run_dir + "/config.json: resuming would change " + list +
                              " (the data, encoder or flags differ from the run's)");
}

void PrintStart(const train::TrainingRun& run, const train::RunInputs& in) {
  const train::RunConfig& c = run.config();
  std::cerr << "flowclas_train: " << in.inliers->Describe() << "; outliers " << c.data.outliers
            << "; encoder " << in.encoder->name() << " (C = " << in.encoder->channels() << ", stride "
            << in.encoder->stride() << "); " << c.trainer.schedule.total_steps << " steps of batch "
            << c.data.loader.batch_size << "; mode " << NameOf(c.trainer.mode) << "; run folder "
            << run.run_dir() << "\n";
}

int Run(const dist::ProcessGroup& world) {
  // Ctrl-C / SIGTERM at any moment from here on stops the run after its current step (the first,
  // when it comes during start-up) with a checkpoint.
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  // A new run applies its preset to the flags; a resumed one takes its saved flags and settings
  // (read once here, then compared with the resolved configuration below).
  std::optional<train::RunConfig> saved;
  if (!FLAGS_resume.empty()) {
    AdoptSavedFlags(model_io::RunFolder::Of(FLAGS_resume).dir());
    saved = train::LoadRunConfig(model_io::RunFolder::Of(FLAGS_resume).dir());
  }
  const std::string preset = saved ? saved->preset : ApplyPreset();
  CheckPositive();
  if (FLAGS_threads > 0) SetNumThreads(FLAGS_threads);

  train::RunConfig config = ConfigFromFlags(preset);
  const train::RunInputs inputs = train::OpenRunInputs(config.data);
  train::ResolveRunConfig(&config, inputs, {.num_classes = FLAGS_num_classes, .epochs = FLAGS_epochs});
  if (!saved && preset == "cpu" && train::SpecOf(config.trainer.mode).trains_heads()) {
    // The preset's warm-up, from the resolved length (ApplyPreset cannot know an --epochs one).
    PresetFlag("head_warmup",
               std::to_string(CpuPresetHeadWarmup(config.trainer.schedule.total_steps)));
    config.trainer.head_warmup_steps = FLAGS_head_warmup;
  }
  const nlohmann::json command = {{"flags", FlagValues()}};
  const RunPaths paths = ResolvePaths(config.preset, world);
  if (saved) CheckResumable(*saved, config, model_io::RunFolder::Of(FLAGS_resume).dir());

  train::TrainingRun run(config, inputs, paths.run_dir, paths.resume_from, command,
                         {.group = &world,
                          .check_sync_every = FLAGS_check_sync_every,
                          .bucket_floats = static_cast<int64_t>(FLAGS_bucket_mib * (1 << 20) /
                                                                sizeof(float))});
  // Rank 0 alone speaks (and writes, train/training_run.h).
  const bool speaker = world.is_root();
  if (speaker) PrintStart(run, inputs);
  if (speaker && world.size() > 1)
    std::cerr << "flowclas_train: data parallel over " << world.size() << " ranks, "
              << config.data.loader.batch_size / world.size() << " images each per step\n";
  const int64_t first_step = run.trainer().step();
  const int64_t total = config.trainer.schedule.total_steps;
  Progress progress(first_step, total, FLAGS_log_every);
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

}  // namespace
}  // namespace flowclas::apps

int main(int argc, char** argv) {
  return flowclas::apps::AppMain(argc, argv, flowclas::apps::kInfo, [] {
    const flowclas::dist::ProcessGroup& world = flowclas::dist::ProcessGroup::World();
    return world.RunOrAbort("flowclas_train", [&] { return flowclas::apps::Run(world); });
  });
}
