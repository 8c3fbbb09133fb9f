#include "train/presets.h"

#include <algorithm>

#include "data/copy_paste_mixer.h"
#include "train/mode_spec.h"
#include "train/run_flags.h"

namespace flowclas::train {

namespace {

constexpr char kHeadWarmupPath[] = "optimisation.head_warmup_steps";

std::vector<Preset> MakePresets() {
  // ALLO's copy-paste differs from the official one beyond the crop (data/copy_paste_mixer.h).
  const data::CopyPasteOptions allo = data::CopyPasteOptions::Allo();
  return {
      // Small and short: the built-in encoder's 34 channels, 256 x 512 crops, 300 steps.
      // alpha weighs a sum over C x h x w dimensions; the official 1e-6 is for 768 x 37 x 74,
      // about 30x more than 34 x 32 x 64. On synthetic:test (300 steps, seed 0) alpha 1e-6 gives
      // AUPRC 33.0 / FPR95 78.5, 2e-5 gives 34.6 / 57.5, 1e-4 gives 25.4 / 70.8.
      // The built-in encoder's channels are different statistics (colour, edges, context), so no
      // per-token LayerNorm across them: without it the flow gains 7-9 AUPRC over seeds 0-2
      // (docs/results.md).
      {"synthetic",
       "the built-in scenes and encoder: a small, short run that finishes in minutes on 2 cores",
       {{"model.input_norm", "none"},
        {"objective.alpha", 2e-5},
        {"model.blocks", 8},
        {"data.loader.mix.height", 256},
        {"data.loader.mix.width", 512},
        {"data.loader.batch_size", 4},
        {"optimisation.total_steps", 300},
        {"optimisation.max_lr", 1e-3},
        {"objective.tau", 0.1},
        {"run.checkpoint_every", 100}}},
      {"cityscapes", "the official Cityscapes + COCO run: the official settings as they are", {}},
      // The official run scaled to 2 CPU cores and the ESPNetv2-Cityscapes encoder (C = 256,
      // stride 8); docs/results.md section 2 measures each choice. AdamW's step is about the
      // learning rate, so the official 1e-6 (for ~111k steps) would not move the weights in 200:
      // 1e-4. alpha weighs a sum over C x h x w dimensions: 2e-5 is 5x the official weight per
      // dimension at 256 x 32 x 64, which fits the density (4e-6 left it 0.35 nats per dimension
      // behind the likelihood-only flow). L = 8 and 256 x 512 crops halve the official depth and
      // side; a crop is a whole CamVid frame. 200 steps of batch 4 take about 18 minutes on one
      // core beside another run.
      // Left official on purpose: the NLL (--nll=exact ranked the anomalies below the inliers)
      // and no clipping (--clip_norm=30 doubled Fishyscapes Static's AUPRC and cut
      // ObstacleTrack's to a quarter over 3 seeds).
      // The heads learn at 10x the flow's rate, and alone on the frozen flow for the first 50
      // steps (a quarter of a shorter run): over 3 seeds FlowCLAS then has 2x the baseline's
      // Fishyscapes Static AUPRC with a 14 points lower FPR95, and gains on AnomalyTrack. It
      // still loses ObstacleTrack at 200 steps, as every FlowCLAS variant did; at 600 steps it
      // wins ObstacleTrack's AUPRC, not its FPR95.
      {"cpu",
       "the official run scaled to 2 CPU cores and the ESPNetv2-Cityscapes encoder "
       "(docs/results.md)",
       {{"data.encoder", "espnetv2_s2.0_cityscapes"},
        {"objective.alpha", 2e-5},
        {"model.blocks", 8},
        {"data.loader.mix.height", 256},
        {"data.loader.mix.width", 512},
        {"data.loader.batch_size", 4},
        {"optimisation.total_steps", 200},
        {"optimisation.max_lr", 1e-4},
        {"optimisation.head_lr_scale", 10},
        {"run.checkpoint_every", 50}},
       /*head_warmup=*/50},
      // The paper's ALLO training: contrastive only (no segmentation head), its own learning
      // rate, temperature, batch, length, crop and copy-paste.
      {"allo",
       "the paper's settings for its ALLO benchmark (contrastive only, no segmentation)",
       {{"optimisation.max_lr", 1e-5},
        {"objective.tau", 0.10},
        {"data.loader.batch_size", 64},
        {"resolution.epochs", 50},
        {"data.loader.mix.height", allo.height},
        {"data.loader.mix.width", allo.width},
        {"data.loader.mix.vflip_probability", allo.vflip_probability},
        {"data.loader.mix.ignore_outlier_background", allo.ignore_outlier_background},
        {"data.loader.mix.gray_outlier_probability", allo.gray_outlier_probability},
        {"objective.mode", NameOf(ObjectiveMode::kCLOnly)}}},
      {"custom", "the official settings on other data (the name when --data is not synthetic)", {}},
  };
}

}  // namespace

RunConfig OfficialRunConfig() {
  RunConfig config;
  config.data.loader.batch_size = 16;
  config.trainer.schedule.total_steps = 0;
  return config;
}

const std::vector<Preset>& Presets() {
  static const std::vector<Preset> presets = MakePresets();
  return presets;
}

const Preset& FindPreset(const std::string& name) {
  std::string names;
  for (const Preset& p : Presets()) {
    if (p.name == name) return p;
    names += (names.empty() ? "" : ", ") + p.name;
  }
  throw ConfigError("unknown preset '" + name + "' (valid: " + names + ")");
}

std::vector<Setting> ApplyPreset(const Preset& preset, const std::set<std::string>& given,
                                 RunConfig* config, Resolution* resolution) {
  config->preset = preset.name;
  std::vector<Setting> set;
  for (const Setting& s : preset.settings) {
    if (given.count(s.path)) continue;
    SetRunSetting(s.path, s.value, config, resolution, "preset " + preset.name);
    set.push_back(s);
  }
  return set;
}

std::vector<Setting> ApplyResolvedPreset(const Preset& preset, const std::set<std::string>& given,
                                         RunConfig* config) {
  TrainerOptions& t = config->trainer;
  if (preset.head_warmup == 0 || given.count(kHeadWarmupPath) || !SpecOf(t.mode).trains_heads())
    return {};
  t.head_warmup_steps = std::min(preset.head_warmup, t.schedule.total_steps / 4);
  return {{kHeadWarmupPath, t.head_warmup_steps}};
}

}  // namespace flowclas::train
