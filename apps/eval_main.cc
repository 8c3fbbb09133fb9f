// flowclas_eval: the benchmark numbers of a trained checkpoint.
//
//   flowclas_eval --checkpoint=runs/latest
//       --benchmarks="fs_static=fishyscapes_static:../shared/data/fishyscapes_static;smiyc_anomaly:DIR"
//   flowclas_eval --checkpoint=best_cityscapes.ckpt     (a released model: README.md)
//       --encoder=dinov2:vitl14:dinov2_vitl14_pretrain.pth,rein=rein_dinov2l_city.pth
//       --benchmarks=...
//
// Per benchmark (section 9 of the method page): AUPRC (trapezoidal, as the paper reports it), AP
// (step-wise, as SMIYC / Fishyscapes / scikit-learn), FPR95 and AUROC over all valid pixels at each
// image's native resolution (padded to the encoder's multiple, void excluded), exact (every score
// sorted) or binned (5000 thresholds, O(bins) memory). Writes into --out (eval/benchmark_run.h):
//   metrics.json, metrics.md          every metric and pixel count, per benchmark
//   pr_curves.png                     the PR curves of all benchmarks
//   <benchmark>_histogram.png         inlier / anomaly score distributions
//   examples/<benchmark>_<name>.png   heatmaps of the first --examples frames
//   threshold.json                    the F1-optimal threshold (or --threshold), per benchmark
//   masks/<benchmark>/<name>.png      binary anomaly masks at that threshold (--write_masks)
// and, on request, score maps in the SegmentMeIfYouCan (HDF5) and Fishyscapes (.npy) layouts.
//
// Under mpirun (dist/process_group.h) the ranks share the frames as eval/benchmark_run.h says:
// the metrics and files are the same at any number of ranks. Rank 0 alone prints and writes.

#include <gflags/gflags.h>

#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include "apps/app_main.h"
#include "apps/enum_flag.h"
#include "apps/image_inputs.h"
#include "apps/progress.h"
#include "deploy/scoring.h"
#include "dist/process_group.h"
#include "eval/benchmark_run.h"
#include "eval/graph_segmenter.h"
#include "eval/metrics_report.h"
#include "graph/buffer_pool.h"
#include "graph/enum_names.h"
#include "graph/parallel.h"
#include "model_io/run_folder.h"

DEFINE_string(checkpoint, "",
              "run folder or checkpoint.bin from flowclas_train, or a released FlowCLAS .ckpt "
              "(required)");
DEFINE_string(benchmarks, "synthetic:test",
              "benchmark specs separated by ';', each [NAME=]SPEC (e.g. "
              "\"fs_static=fishyscapes_static:DIR;smiyc_anomaly:DIR\")");
DEFINE_string(mode, "exact",
              "exact: every score sorted [Cityscapes benchmarks] | binned: 5000 thresholds [ALLO]");
DEFINE_string(out, "", "output folder; empty: <run folder>/eval");
DEFINE_string(encoder, "",
              "encoder spec; empty: the one the checkpoint was trained with (required with a "
              "released .ckpt)");
DEFINE_string(formula, "official",
              "score formula: official | paper | density (adds the flow's "
              "log-det: the exact log-likelihood; layers/flowclas_model.h)");
DEFINE_bool(smooth, false, "mask-based score smoothing (section 7) before the metrics");
DEFINE_string(masks, "",
              "with --smooth: <masks>/<benchmark>/<name>[.png]; empty: built-in segmenter");
DEFINE_int32(examples, 4, "heatmap examples written per benchmark");
DEFINE_string(threshold, "f1", "binary-mask threshold: f1 (F1-optimal per benchmark) or a number");
DEFINE_bool(write_masks, false, "write binary anomaly masks at --threshold");
DEFINE_string(export_smiyc, "",
              "also write SegmentMeIfYouCan score files (HDF5) under this root, as the benchmark "
              "reads them: ROOT/anomaly_p/METHOD/{AnomalyTrack-all|ObstacleTrack-all}/FRAME.hdf5 "
              "for the smiyc_anomaly / smiyc_obstacle benchmarks (FRAME: the image's file stem)");
DEFINE_string(export_method, "flowclas", "the method name of the SMIYC export (its folder name)");
DEFINE_string(export_fishyscapes, "", "also write Fishyscapes <name>_anomaly.npy files here");
DEFINE_int32(threads, 0, "compute threads (0: all cores)");

namespace flowclas::apps {
namespace {

const AppInfo kInfo = {
    "flowclas_eval",
    "benchmark metrics (AUPRC, AP, FPR95, AUROC) of a trained FlowCLAS checkpoint",
    {{"input", {"checkpoint", "benchmarks", "encoder"}},
     {"scoring", {"formula", "smooth", "masks", "mode", "threads"}},
     {"output", {"out", "examples", "threshold", "write_masks", "export_smiyc", "export_method",
                 "export_fishyscapes"}}}};

namespace fs = std::filesystem;

// --threshold: "f1" (nothing: the F1-optimal one) or a finite number, any sign (the density
// formula's scores are log-likelihoods).
std::optional<double> ThresholdFlag() {
  if (FLAGS_threshold == "f1") return std::nullopt;
  size_t used = 0;
  double threshold = NAN;
  try {
    threshold = std::stod(FLAGS_threshold, &used);
  } catch (const std::exception&) {
  }
  if (used != FLAGS_threshold.size() || !std::isfinite(threshold))
    throw std::invalid_argument("--threshold: expected f1 or a number, got '" + FLAGS_threshold +
                                "'");
  return threshold;
}

// The ranks of `world`, sharing the frames through its gather.
eval::RankGroup RanksOf(const dist::ProcessGroup& world) {
  return {world.rank(), world.size(),
          [&world](const std::string& mine) { return world.GatherToRoot(mine); }};
}

// What a person sees of the run on rank 0: a line per benchmark, its progress and the notes.
void ReportOnStderr(eval::BenchmarkRunOptions* options, std::optional<Progress>* progress) {
  options->on_benchmark = [progress](const std::string& name, int64_t frames) {
    std::cerr << "flowclas_eval: " << name << " (" << frames << " frames)\n";
    progress->emplace(0, frames, 5);
  };
  options->on_frame = [progress](int64_t i, int64_t frames) {
    (*progress)->Update(i, {});
    if (i + 1 == frames) (*progress)->Finish();
  };
  options->on_note = [](const std::string& line) {
    std::cerr << "flowclas_eval: " << line << "\n";
  };
}

int Run(const dist::ProcessGroup& world) {
  if (FLAGS_threads > 0) SetNumThreads(FLAGS_threads);
  eval::BenchmarkRunOptions options{
      .mode = EnumFlag<eval::MetricsMode>("mode", FLAGS_mode),
      .examples = FLAGS_examples,
      .threshold = ThresholdFlag(),
      .write_masks = FLAGS_write_masks,
      .smiyc_root = FLAGS_export_smiyc,
      .smiyc_method = FLAGS_export_method,
      .fishyscapes_root = FLAGS_export_fishyscapes,
      .ranks = RanksOf(world)};
  const std::vector<eval::BenchmarkName> names =
      ParseFlag("benchmarks", [] { return eval::ParseBenchmarkList(FLAGS_benchmarks); });
  if (FLAGS_checkpoint.empty())
    throw std::invalid_argument("--checkpoint is required (a run folder or checkpoint.bin)");
  const ScoreFormula formula = EnumFlag<ScoreFormula>("formula", FLAGS_formula);
  const deploy::TrainedScorer trained(FLAGS_checkpoint, FLAGS_encoder, formula);
  options.out =
      FLAGS_out.empty() ? model_io::RunFolder::Of(trained.checkpoint_path()).eval_dir() : FLAGS_out;
  std::vector<eval::Benchmark> benchmarks;
  for (const eval::BenchmarkName& b : names) {
    auto in = std::make_shared<const ImageInputs>(b.spec);
    benchmarks.push_back({b.name, b.spec, in->size(), [in](int64_t i) {
                            data::Sample s = in->Get(i);
                            return eval::BenchmarkFrame{s.name, s.image, s.labels};
                          }});
  }
  const deploy::Scorer& scorer = trained.scorer();
  std::string scoring;  // the benchmark of the last frame scored
  auto score = [&](const std::string& benchmark, const eval::BenchmarkFrame& frame) {
    // A benchmark's frames have other sizes than the one before's, whose buffers would only sit
    // in the pool beside theirs (graph/buffer_pool.h; docs/performance.md: 17 % more peak memory
    // over two dev benchmarks): give them back first.
    if (benchmark != scoring) {
      ReleaseCachedBuffers();
      scoring = benchmark;
    }
    cv::Mat scores = scorer.Score(frame.image).scores;
    if (FLAGS_smooth) {
      const std::string root =
          FLAGS_masks.empty() ? "" : (fs::path(FLAGS_masks) / benchmark).string();
      eval::SmoothScoresFromMasksOrSegments(deploy::MaskPathFor(root, frame.name), frame.image,
                                            &scores);
    }
    return scores;
  };
  std::optional<Progress> progress;
  if (world.is_root()) ReportOnStderr(&options, &progress);
  const std::vector<eval::DatasetMetrics> rows = eval::RunBenchmarks(benchmarks, score, options);
  if (!world.is_root()) return 0;
  std::cout << eval::MetricsMarkdown(rows);
  std::cerr << "flowclas_eval: metrics, PR curves, histograms and examples in " << options.out
            << "\n";
  return 0;
}

}  // namespace
}  // namespace flowclas::apps

int main(int argc, char** argv) {
  return flowclas::apps::AppMain(argc, argv, flowclas::apps::kInfo, [] {
    const flowclas::dist::ProcessGroup& world = flowclas::dist::ProcessGroup::World();
    return world.RunOrAbort("flowclas_eval", [&] { return flowclas::apps::Run(world); });
  });
}
