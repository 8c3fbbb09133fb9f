// flowclas_train: trains FlowCLAS on frozen encoder features with Outlier Exposure.
//
//   flowclas_train                                  # synthetic scenes, built-in encoder, minutes
//   flowclas_train --preset=cityscapes --data=cityscapes:DIR --outliers=coco:DIR
//                  --encoder=espnetv2_s2.0_cityscapes                 (one command line)
//   flowclas_train --resume=runs/latest             # continues bit-for-bit
//
// Every hyperparameter of the method is a flag whose default is the official value; a preset
// (synthetic, cityscapes, allo) changes the flags not given on the command line. With no flags
// the "synthetic" preset applies: a short, small run that finishes in minutes on 2 cores.

#include <gflags/gflags.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "apps/app_main.h"
#include "apps/progress.h"
#include "apps/run_folder.h"
#include "apps/trainer.h"
#include "data/dataset_spec.h"
#include "data/encoder_factory.h"
#include "graph/parallel.h"

DEFINE_string(preset, "", "synthetic | cityscapes | allo; empty: synthetic when --data is synthetic");
// Data
DEFINE_string(data, "synthetic:train", "anomaly-free training set spec (e.g. cityscapes:DIR, camvid:DIR)");
DEFINE_string(outliers, "synthetic", "outlier bank spec for Outlier Exposure (e.g. coco:DIR)");
DEFINE_string(encoder, "builtin", "frozen encoder: builtin, a committed name, or onnx:DESC.json");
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
DEFINE_int32(proj_dim, 128, "projection head channels C' [official 128]; 0 = none");
DEFINE_int32(num_classes, 0, "segmentation classes K; 0 = the training set's");
DEFINE_bool(invertible_backward, false, "memory mode: the flow's backward rebuilds activations by "
            "inversion instead of storing them (same gradients, about one more forward pass)");
// Objective
DEFINE_string(mode, "full", "objective (paper Table 5): baseline, segmentation, binary_seg_oe, "
              "k_plus_1_seg_oe, outlier_min_oe, cl_only, full [official]");
DEFINE_double(alpha, 1e-6, "weight of the NLL term [official 1e-6]");
DEFINE_double(tau, 0.13, "InfoNCE temperature [official Cityscapes 0.13, ALLO 0.10]");
DEFINE_int32(max_views, 512, "cap on the contrastive set size N [official 512]");
DEFINE_double(ce_weight, 0.5, "cross-entropy weight [official 0.5; paper 1]");
DEFINE_double(lovasz_weight, 0.5, "Lovasz-Softmax weight [official 0.5; paper 1]");
DEFINE_string(lovasz_norm, "classes", "classes: sum / K [official] | present: mean over present");
DEFINE_string(nll, "official", "official: image log-det x inlier fraction | exact: masked per-pixel");
// Optimisation
DEFINE_double(lr, 1e-6, "max learning rate of the one-cycle schedule [official 1e-6]");
DEFINE_int64(steps, 0, "training steps; 0 = --epochs x steps per epoch");
DEFINE_int32(epochs, 600, "epochs when --steps is 0 [official 600]");
DEFINE_double(warmup, 0.3, "warm-up fraction of the steps [official 0.3]");
DEFINE_double(weight_decay, 1e-5, "AdamW decay on the heads' weights and mu, log sigma [official]");
DEFINE_double(clip_norm, 0, "global gradient-norm clip; 0 = off [official]");
// Run
DEFINE_string(run_dir, "", "run folder; empty: a new runs/<date>-<time>-<preset>");
DEFINE_string(runs_root, "runs", "where new run folders go");
DEFINE_string(resume, "", "run folder (or its checkpoint.bin) to continue");
DEFINE_int32(checkpoint_every, 200, "steps between checkpoints (and one at the end)");
DEFINE_int64(stop_after, 0, "stop with a checkpoint after this many steps of this invocation "
             "(as an interruption would; continue with --resume); 0 = run to the end");
DEFINE_int32(log_every, 10, "steps between log lines when not on a terminal");

namespace flowclas::apps {
namespace {

std::atomic<bool> g_interrupted{false};
void OnSignal(int) { g_interrupted = true; }

// Sets a flag's value unless the command line gave it.
void PresetFlag(const char* name, const std::string& value) {
  gflags::SetCommandLineOptionWithMode(name, value.c_str(), gflags::SET_FLAG_IF_DEFAULT);
}

std::string ApplyPreset() {
  std::string preset = FLAGS_preset;
  if (preset.empty()) preset = FLAGS_data.rfind("synthetic", 0) == 0 ? "synthetic" : "custom";
  if (preset == "synthetic") {
    // Small and short: the built-in encoder's 34 channels, 256 x 512 crops, 300 steps. alpha
    // weighs a sum over C x h x w dimensions; the official 1e-6 is for 768 x 37 x 74, about 30x
    // more than 34 x 32 x 64. Measured on synthetic:test (300 steps, seed 0): alpha 1e-6 gives
    // AUPRC 33.0 / FPR95 78.5, 2e-5 gives 34.6 / 57.5, 1e-4 gives 25.4 / 70.8.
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
                                "' (expected synthetic, cityscapes or allo)");
  }
  return preset;
}

template <typename E>
E Choose(const char* flag, const std::string& value,
         const std::vector<std::pair<std::string, E>>& choices) {
  std::string names;
  for (const auto& [name, e] : choices) {
    if (name == value) return e;
    names += (names.empty() ? "" : ", ") + name;
  }
  throw std::invalid_argument(std::string("--") + flag + ": unknown value '" + value +
                              "' (expected " + names + ")");
}

void Positive(const char* flag, double value) {
  if (!(value > 0))
    throw std::invalid_argument(std::string("--") + flag + " must be positive, got " +
                                std::to_string(value));
}

int Run() {
  const std::string preset = ApplyPreset();
  for (auto [flag, v] : {std::pair{"crop_height", double(FLAGS_crop_height)},
                         {"crop_width", double(FLAGS_crop_width)}, {"batch", double(FLAGS_batch)},
                         {"blocks", double(FLAGS_blocks)}, {"lr", FLAGS_lr}, {"tau", FLAGS_tau},
                         {"clamp", FLAGS_clamp}, {"checkpoint_every", double(FLAGS_checkpoint_every)}})
    Positive(flag, v);
  if (FLAGS_threads > 0) SetNumThreads(FLAGS_threads);

  std::shared_ptr<const data::Dataset> inliers = data::OpenDataset(FLAGS_data);
  std::shared_ptr<const data::OutlierBank> outliers = data::OpenOutlierBank(FLAGS_outliers);
  std::shared_ptr<const data::Encoder> encoder = data::OpenEncoder(FLAGS_encoder);

  TrainerOptions t;
  t.seed = FLAGS_seed;
  t.model.channels = encoder->channels();
  t.model.blocks = FLAGS_blocks;
  t.model.subnet = Choose<std::string>("subnet", FLAGS_subnet, {{"residual", "residual"}, {"simple", "simple"}});
  t.model.coupling.clamp = FLAGS_clamp;
  t.model.coupling.clamp_kind = Choose<SoftClampKind>(
      "clamp_kind", FLAGS_clamp_kind, {{"tanh", SoftClampKind::kTanh}, {"tanh_scaled", SoftClampKind::kTanhScaled}});
  t.model.projection_channels = FLAGS_proj_dim;
  t.model.seed = FLAGS_seed;
  t.model.invertible_backward = FLAGS_invertible_backward;
  try {
    t.objective.mode = ParseObjectiveMode(FLAGS_mode);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--mode: ") + e.what());
  }
  const int k = FLAGS_num_classes > 0 ? FLAGS_num_classes : inliers->num_classes();
  switch (t.objective.mode) {
    case ObjectiveMode::kBaseline: case ObjectiveMode::kOutlierMinOE: case ObjectiveMode::kCLOnly:
      t.model.num_classes = 0; break;
    case ObjectiveMode::kBinarySegOE: t.model.num_classes = 2; break;
    case ObjectiveMode::kKPlus1SegOE: t.model.num_classes = k + 1; break;
    default: t.model.num_classes = k;
  }
  // Only the contrastive modes use the projection head.
  if (t.objective.mode != ObjectiveMode::kCLOnly && t.objective.mode != ObjectiveMode::kFull)
    t.model.projection_channels = 0;
  t.objective.alpha = FLAGS_alpha;
  t.objective.ce_weight = FLAGS_ce_weight;
  t.objective.lovasz_weight = FLAGS_lovasz_weight;
  t.objective.contrastive.tau = FLAGS_tau;
  t.objective.contrastive.max_views = FLAGS_max_views;
  t.objective.lovasz.normalization = Choose<LovaszNormalization>(
      "lovasz_norm", FLAGS_lovasz_norm,
      {{"classes", LovaszNormalization::kNumClasses}, {"present", LovaszNormalization::kPresentClasses}});
  t.objective.nll.logdet = Choose<NllLogDet>("nll", FLAGS_nll,
                                             {{"official", NllLogDet::kOfficial}, {"exact", NllLogDet::kExactMasked}});
  t.weight_decay = FLAGS_weight_decay;
  t.clip_norm = FLAGS_clip_norm;

  data::TrainLoaderOptions lo;
  lo.batch_size = FLAGS_batch;
  lo.seed = FLAGS_seed;
  lo.num_threads = FLAGS_loader_threads;
  lo.mix = preset == "allo" ? data::CopyPasteOptions::Allo() : data::CopyPasteOptions();
  lo.mix.height = FLAGS_crop_height;
  lo.mix.width = FLAGS_crop_width;
  const int64_t steps_per_epoch = std::max<int64_t>(1, inliers->size() / FLAGS_batch);
  t.schedule.max_lr = FLAGS_lr;
  t.schedule.total_steps = FLAGS_steps > 0 ? FLAGS_steps : int64_t(FLAGS_epochs) * steps_per_epoch;
  t.schedule.warmup_fraction = FLAGS_warmup;

  // Run folder: the resumed one, or a new one.
  std::string run_dir = FLAGS_run_dir;
  std::string resume_from;
  if (!FLAGS_resume.empty()) {
    namespace fs = std::filesystem;
    const bool is_dir = fs::is_directory(FLAGS_resume);
    resume_from = is_dir ? (fs::path(FLAGS_resume) / "checkpoint.bin").string() : FLAGS_resume;
    if (run_dir.empty()) run_dir = is_dir ? FLAGS_resume : fs::path(FLAGS_resume).parent_path().string();
  }
  Trainer trainer(t);
  if (!resume_from.empty()) trainer.Restore(Archive::Load(resume_from));
  run_dir = MakeRunFolder(run_dir, FLAGS_runs_root, preset);
  const std::string checkpoint_path = run_dir + "/checkpoint.bin";

  nlohmann::json config;
  std::vector<gflags::CommandLineFlagInfo> flags;
  gflags::GetAllFlags(&flags);
  for (const auto& f : flags)
    if (f.filename.find("train_main.cc") != std::string::npos) config[f.name] = f.current_value;
  config["preset"] = preset;
  config["resolved"] = {{"channels", t.model.channels}, {"num_classes", t.model.num_classes},
                        {"total_steps", t.schedule.total_steps}, {"steps_per_epoch", steps_per_epoch},
                        {"encoder_stride", encoder->stride()}};
  WriteJsonFile(run_dir + "/config.json", config);
  JsonlLog log(run_dir + "/log.jsonl");

  std::cerr << "flowclas_train: " << inliers->Describe() << "; outliers " << FLAGS_outliers
            << "; encoder " << encoder->name() << " (C = " << encoder->channels() << ", stride "
            << encoder->stride() << "); " << t.schedule.total_steps << " steps of batch "
            << FLAGS_batch << "; mode " << FLAGS_mode << "; run folder " << run_dir << "\n";

  lo.start_step = trainer.step();
  data::TrainLoader loader(inliers, outliers, encoder, lo);
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  Progress progress(trainer.step(), t.schedule.total_steps, FLAGS_log_every);
  auto save = [&] {
    Archive checkpoint = trainer.Checkpoint();
    checkpoint.PutString("config.encoder", FLAGS_encoder);  // what flowclas_infer / _eval encode with
    checkpoint.Save(checkpoint_path);
  };
  while (trainer.step() < t.schedule.total_steps) {
    const data::TrainBatch batch = loader.Next();
    const StepReport r = trainer.Step(batch);
    const ObjectiveResult<float>& e = r.terms;
    log.Write({{"step", r.step}, {"loss", e.total}, {"ml", e.ml}, {"nats_per_dim", e.nats_per_dim},
               {"con", e.con}, {"ce", e.ce}, {"lovasz", e.lovasz}, {"n", e.contrastive_n},
               {"lr", r.lr}, {"grad_norm", r.grad_norm}, {"it_per_s", progress.iterations_per_second()}});
    progress.Update(r.step, {{"loss", e.total}, {"ml", e.ml}, {"con", e.con}, {"ce", e.ce},
                             {"lov", e.lovasz}, {"lr", r.lr}});
    if (trainer.step() % FLAGS_checkpoint_every == 0 || trainer.step() == t.schedule.total_steps) save();
    const bool stop = FLAGS_stop_after > 0 && trainer.step() - lo.start_step >= FLAGS_stop_after;
    if ((g_interrupted || stop) && trainer.step() < t.schedule.total_steps) {
      save();
      progress.Finish();
      std::cerr << "flowclas_train: " << (g_interrupted ? "interrupted" : "stopped") << " at step "
                << trainer.step()
                << "; checkpoint written to " << checkpoint_path << " (continue with --resume="
                << run_dir << ")\n";
      return 0;
    }
  }
  progress.Finish();
  if (trainer.skipped_contrastive_steps() > 0)
    std::cerr << "flowclas_train: " << trainer.skipped_contrastive_steps()
              << " steps had no contrastive pairs (N = 0)\n";
  std::cerr << "flowclas_train: done; checkpoint " << checkpoint_path << "\n";
  std::cout << run_dir << "\n";
  return 0;
}

}  // namespace
}  // namespace flowclas::apps

int main(int argc, char** argv) {
  return flowclas::apps::AppMain(argc, argv, "flowclas_train", "trains FlowCLAS; see --help for every flag and its official default", flowclas::apps::Run);
}
