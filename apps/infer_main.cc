// flowclas_infer: per-pixel anomaly scores for images, from a trained checkpoint.
//
//   flowclas_infer --checkpoint=runs/latest --images=frames/ --out=scores/
//
// Per image <name>: <name>_score.npy (float32 anomaly scores at the image's resolution),
// <name>_loglik.npy (log p_Z per feature cell), <name>_heatmap.png (scores over the image).
// With --smooth, scores are smoothed over class-agnostic masks (section 7 of the method page):
// --masks gives a mask folder / instance PNGs per image, else the built-in segmenter is used.

#include <gflags/gflags.h>

#include <cstdio>
#include <filesystem>
#include <iostream>

#include "apps/app_main.h"
#include "apps/enum_flag.h"
#include "apps/image_inputs.h"
#include "apps/progress.h"
#include "deploy/scoring.h"
#include "eval/graph_segmenter.h"
#include "eval/heatmap.h"
#include "eval/npy_io.h"
#include "eval/rgb_png.h"
#include "graph/parallel.h"
#include "model_io/run_folder.h"

DEFINE_string(checkpoint, "",
              "run folder or checkpoint.bin from flowclas_train, or a released FlowCLAS .ckpt "
              "(required)");
DEFINE_string(images, "", "image files (comma-separated), a folder, or a dataset spec (required)");
DEFINE_string(out, "", "output folder; empty: <run folder>/infer");
DEFINE_string(encoder, "",
              "encoder spec; empty: the one the checkpoint was trained with (required with a "
              "released .ckpt)");
DEFINE_string(formula, "official",
              "score: official 1 - exp(mean(-u^2/2 - log sigma)) | paper | "
              "density (with the flow's log-det)");
DEFINE_bool(smooth, false, "mask-based score smoothing (section 7)");
DEFINE_string(masks, "", "with --smooth: folder of per-image mask folders / instance PNGs "
              "(<masks>/<name>[.png]); empty: the built-in class-agnostic segmenter");
DEFINE_bool(heatmaps, true, "write <name>_heatmap.png overlays");
DEFINE_int32(threads, 0, "compute threads (0: all cores)");

namespace flowclas::apps {
namespace {

const AppInfo kInfo = {"flowclas_infer",
                       "per-pixel anomaly scores, log-likelihoods and heatmaps of images from a "
                       "trained FlowCLAS checkpoint",
                       {{"input", {"checkpoint", "images", "encoder"}},
                        {"scoring", {"formula", "smooth", "masks", "threads"}},
                        {"output", {"out", "heatmaps"}}}};

int Run() {
  if (FLAGS_checkpoint.empty())
    throw std::invalid_argument("--checkpoint is required (a run folder or checkpoint.bin)");
  const ScoreFormula formula = EnumFlag<ScoreFormula>("formula", FLAGS_formula);
  if (FLAGS_threads > 0) SetNumThreads(FLAGS_threads);
  const deploy::TrainedScorer trained(FLAGS_checkpoint, FLAGS_encoder, formula);
  const deploy::Scorer& scorer = trained.scorer();
  const std::string& checkpoint_path = trained.checkpoint_path();
  if (FLAGS_images.empty())
    throw std::invalid_argument("--images is required (files, a folder or a dataset spec)");
  const ImageInputs inputs(FLAGS_images);
  const std::string out =
      FLAGS_out.empty() ? model_io::RunFolder::Of(checkpoint_path).infer_dir() : FLAGS_out;
  std::filesystem::create_directories(out);

  Progress progress(0, inputs.size(), 1);
  for (int64_t i = 0; i < inputs.size(); ++i) {
    const data::Sample s = inputs.Get(i);
    deploy::ScoredImage scored = scorer.Score(s.image);
    if (FLAGS_smooth)
      eval::SmoothScoresFromMasksOrSegments(deploy::MaskPathFor(FLAGS_masks, s.name), s.image, &scored.scores);
    const std::string stem = (std::filesystem::path(out) / s.name).string();
    eval::WriteNpy(stem + "_score.npy", scored.scores);
    eval::WriteNpy(stem + "_loglik.npy", scored.log_likelihood);
    if (FLAGS_heatmaps)
      eval::WriteRgbPng(stem + "_heatmap.png",
                        eval::RenderHeatmapOverlay(s.image, scored.scores, s.labels));
    progress.Update(i, {});
  }
  progress.Finish();
  std::cerr << "flowclas_infer: " << inputs.size() << " images scored into " << out << "\n";
  std::cout << out << "\n";
  return 0;
}

}  // namespace
}  // namespace flowclas::apps

int main(int argc, char** argv) {
  return flowclas::apps::AppMain(argc, argv, flowclas::apps::kInfo, flowclas::apps::Run);
}
