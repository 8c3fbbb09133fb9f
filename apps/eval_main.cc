// flowclas_eval: the benchmark numbers of a trained checkpoint.
//
//   flowclas_eval --checkpoint=runs/latest
//       --benchmarks="fs_static=fishyscapes_static:../shared/data/fishyscapes_static;smiyc_anomaly:DIR"
//   flowclas_eval --checkpoint=best_cityscapes.ckpt     (a released model: README.md)
//       --encoder=dinov2:vitl14:dinov2_vitl14_pretrain.pth,rein=rein_dinov2l_city.pth --benchmarks=...
//
// Per benchmark (section 9 of the method page): AUPRC (trapezoidal, as the paper reports it), AP
// (step-wise, as SMIYC / Fishyscapes / scikit-learn), FPR95 and AUROC over all valid pixels at each
// image's native resolution (padded to the encoder's multiple, void excluded), exact (every score
// sorted) or binned (5000 thresholds, O(bins) memory). Writes into --out:
//   metrics.json, metrics.md          every metric and pixel count, per benchmark
//   pr_curves.png                     the PR curves of all benchmarks
//   <benchmark>_histogram.png         inlier / anomaly score distributions
//   examples/<benchmark>_<name>.png   heatmaps of the first --examples frames
//   threshold.json                    the F1-optimal threshold (or --threshold), per benchmark
//   masks/<benchmark>/<name>.png      binary anomaly masks at that threshold (--write_masks)
// and, on request, score maps in the SegmentMeIfYouCan (HDF5) and Fishyscapes (.npy) layouts.
//
// Under mpirun (dist/process_group.h) the ranks score the images in rounds: in round k rank r
// scores image k N + r, and rank 0 gathers each round's score and label maps and adds them in
// image order, exactly as one process would, so the metrics are the same at any N. Rank 0 alone
// prints and writes.

#include <gflags/gflags.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>

#include "apps/app_main.h"
#include "apps/enum_flag.h"
#include "apps/image_inputs.h"
#include "apps/progress.h"
#include "deploy/scoring.h"
#include "dist/process_group.h"
#include "eval/benchmark_export.h"
#include "eval/binned_metrics.h"
#include "eval/exact_metrics.h"
#include "eval/graph_segmenter.h"
#include "eval/heatmap.h"
#include "eval/metrics_report.h"
#include "eval/pr_curve_plot.h"
#include "eval/rgb_png.h"
#include "eval/score_histogram.h"
#include "graph/parallel.h"
#include "model_io/run_folder.h"

DEFINE_string(checkpoint, "",
              "run folder or checkpoint.bin from flowclas_train, or a released FlowCLAS .ckpt "
              "(required)");
DEFINE_string(benchmarks, "synthetic:test",
              "benchmark specs separated by ';', each [NAME=]SPEC (e.g. "
              "\"fs_static=fishyscapes_static:DIR;smiyc_anomaly:DIR\")");
DEFINE_string(mode, "exact", "exact: every score sorted [Cityscapes benchmarks] | binned: 5000 thresholds [ALLO]");
DEFINE_string(out, "", "output folder; empty: <run folder>/eval");
DEFINE_string(encoder, "",
              "encoder spec; empty: the one the checkpoint was trained with (required with a "
              "released .ckpt)");
DEFINE_string(formula, "official",
              "score formula: official | paper | density (adds the flow's "
              "log-det: the exact log-likelihood; layers/flowclas_model.h)");
DEFINE_bool(smooth, false, "mask-based score smoothing (section 7) before the metrics");
DEFINE_string(masks, "", "with --smooth: <masks>/<benchmark>/<name>[.png]; empty: built-in segmenter");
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

struct Benchmark {
  std::string name, spec;
};

std::vector<Benchmark> ParseBenchmarks(const std::string& list) {
  std::vector<Benchmark> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ';');) {
    if (item.empty()) continue;
    // "NAME=SPEC" when '=' comes before the spec's first ',' or ':' (spec options use '=' too).
    size_t eq = item.find('=');
    if (eq != std::string::npos && eq > item.find_first_of(",:")) eq = std::string::npos;
    const std::string spec = eq == std::string::npos ? item : item.substr(eq + 1);
    std::string name = eq == std::string::npos ? spec.substr(0, spec.find_first_of(",:")) : item.substr(0, eq);
    for (const Benchmark& b : out)
      if (b.name == name) name += "_" + std::to_string(out.size());
    out.push_back({name, spec});
  }
  if (out.empty()) throw std::invalid_argument("--benchmarks: no benchmark given");
  return out;
}

// One scored frame as bytes, for the gather to rank 0: the name, the size, the CV_32F scores and
// the CV_8U labels.
struct Frame {
  std::string name;
  cv::Mat scores, labels;
};

template <typename V>
void Put(std::string* out, const V& v) {
  out->append(reinterpret_cast<const char*>(&v), sizeof(v));
}

template <typename V>
V Take(const std::string& in, size_t* at) {
  V v;
  std::memcpy(&v, in.data() + *at, sizeof(v));
  *at += sizeof(v);
  return v;
}

std::string PackFrame(const Frame& f) {
  std::string out;
  Put(&out, uint64_t(f.name.size()));
  out += f.name;
  Put(&out, int32_t(f.scores.rows));
  Put(&out, int32_t(f.scores.cols));
  const cv::Mat scores = f.scores.clone(), labels = f.labels.clone();  // continuous
  out.append(reinterpret_cast<const char*>(scores.data), scores.total() * sizeof(float));
  out.append(reinterpret_cast<const char*>(labels.data), labels.total());
  return out;
}

Frame UnpackFrame(const std::string& in) {
  size_t at = 0;
  Frame f;
  const auto n = Take<uint64_t>(in, &at);
  f.name = in.substr(at, n);
  at += n;
  const auto rows = Take<int32_t>(in, &at), cols = Take<int32_t>(in, &at);
  f.scores.create(rows, cols, CV_32FC1);
  f.labels.create(rows, cols, CV_8UC1);
  std::memcpy(f.scores.data, in.data() + at, f.scores.total() * sizeof(float));
  at += f.scores.total() * sizeof(float);
  std::memcpy(f.labels.data, in.data() + at, f.labels.total());
  return f;
}

int Run(const dist::ProcessGroup& world) {
  const bool writer = world.is_root();
  if (FLAGS_threads > 0) SetNumThreads(FLAGS_threads);
  if (FLAGS_mode != "exact" && FLAGS_mode != "binned")
    throw std::invalid_argument("--mode: unknown value '" + FLAGS_mode + "' (expected exact or binned)");
  double fixed_threshold = -1;
  if (FLAGS_threshold != "f1") {
    try {
      fixed_threshold = std::stod(FLAGS_threshold);
    } catch (const std::exception&) {
      throw std::invalid_argument("--threshold: expected f1 or a number, got '" + FLAGS_threshold + "'");
    }
  }
  const std::vector<Benchmark> benchmarks = ParseBenchmarks(FLAGS_benchmarks);
  const ScoreFormula formula = EnumFlag<ScoreFormula>("formula", FLAGS_formula);
  const deploy::TrainedScorer trained(FLAGS_checkpoint, FLAGS_encoder, formula);
  const deploy::Scorer& scorer = trained.scorer();
  const std::string& checkpoint_path = trained.checkpoint_path();
  // Open every benchmark before the long work, so a bad spec fails at once.
  std::vector<std::unique_ptr<ImageInputs>> inputs;
  for (const Benchmark& b : benchmarks) {
    inputs.push_back(std::make_unique<ImageInputs>(b.spec));
    if (inputs.back()->Get(0).labels.empty())
      throw std::invalid_argument(b.spec + ": not a benchmark with pixel labels");
  }
  const std::string out =
      FLAGS_out.empty() ? model_io::RunFolder::Of(checkpoint_path).eval_dir() : FLAGS_out;
  if (writer) fs::create_directories(fs::path(out) / "examples");
  const int ranks = world.size();

  std::vector<eval::DatasetMetrics> rows;
  std::vector<eval::PrSeries> curves;
  nlohmann::json thresholds;
  for (size_t d = 0; d < benchmarks.size(); ++d) {
    const Benchmark& bench = benchmarks[d];
    eval::ExactMetrics exact;
    eval::BinnedMetrics binned;
    eval::ScoreHistogram histogram;
    std::vector<std::pair<std::string, cv::Mat>> kept;  // scores, for the binary masks
    if (writer) std::cerr << "flowclas_eval: " << bench.name << " (" << inputs[d]->size() << " frames)\n";
    // The SMIYC dataset folder follows the benchmark's naming, not ours (eval/benchmark_export.h).
    std::string smiyc_dataset;
    if (!FLAGS_export_smiyc.empty()) {
      const std::string kind = bench.spec.substr(0, bench.spec.find_first_of(",:"));
      if (kind == "smiyc_anomaly" || kind == "smiyc_obstacle")
        smiyc_dataset = eval::SmiycSubmissionDataset(kind == "smiyc_anomaly"
                                                         ? eval::SmiycTrackKind::kAnomaly
                                                         : eval::SmiycTrackKind::kObstacle);
      else if (writer)
        std::cerr << "flowclas_eval: " << bench.name
                  << ": not a SMIYC benchmark (smiyc_anomaly, smiyc_obstacle), no SMIYC export\n";
    }
    const int64_t frames = inputs[d]->size();
    Progress progress(0, frames, 5);
    // Frame i, scored (here or on another rank), in image order on rank 0.
    auto add = [&](int64_t i, const Frame& f, const cv::Mat& image) {
      const std::string frame = bench.name + "/" + f.name;
      if (FLAGS_mode == "exact")
        exact.Add(f.scores, f.labels, frame);
      else
        binned.Add(f.scores, f.labels, frame);
      histogram.Add(f.scores, f.labels, frame);
      if (i < FLAGS_examples)
        eval::WriteRgbPng((fs::path(out) / "examples" / (bench.name + "_" + f.name + ".png")).string(),
                          eval::RenderHeatmapOverlay(image.empty() ? inputs[d]->Get(i).image : image,
                                                     f.scores, f.labels));
      if (!smiyc_dataset.empty())
        eval::WriteSmiycFrame(FLAGS_export_smiyc, FLAGS_export_method, smiyc_dataset, f.name,
                              f.scores);
      if (!FLAGS_export_fishyscapes.empty())
        eval::WriteFishyscapesFrame((fs::path(FLAGS_export_fishyscapes) / bench.name).string(), f.name,
                                    f.scores);
      if (FLAGS_write_masks) kept.emplace_back(f.name, f.scores);
      progress.Update(i, {});
    };
    for (int64_t round = 0; round * ranks < frames; ++round) {
      const int64_t mine = round * ranks + world.rank();
      Frame f;
      cv::Mat image;
      if (mine < frames) {
        data::Sample s = inputs[d]->Get(mine);
        deploy::ScoredImage scored = scorer.Score(s.image);
        if (FLAGS_smooth)
          eval::SmoothScoresFromMasksOrSegments(
              deploy::MaskPathFor(FLAGS_masks.empty() ? "" : (fs::path(FLAGS_masks) / bench.name).string(), s.name),
              s.image, &scored.scores);
        f = {s.name, scored.scores, s.labels};
        image = s.image;
      }
      if (ranks == 1) {
        add(mine, f, image);
        continue;
      }
      const std::vector<std::string> gathered = world.GatherToRoot(mine < frames ? PackFrame(f) : "");
      for (int r = 0; writer && r < ranks && round * ranks + r < frames; ++r)
        add(round * ranks + r, UnpackFrame(gathered[r]), r == 0 ? image : cv::Mat());
    }
    if (!writer) continue;
    progress.Finish();
    const eval::PixelMetrics m = FLAGS_mode == "exact" ? exact.Compute() : binned.Compute();
    if (!m.defined()) std::cerr << "flowclas_eval: " << bench.name << ": " << m.problem << "\n";
    rows.push_back({bench.name, m});
    if (m.defined()) curves.push_back({bench.name, m});
    eval::WriteRgbPng((fs::path(out) / (bench.name + "_histogram.png")).string(),
                      eval::RenderScoreHistogram(histogram, {.title = bench.name + ": anomaly scores"}));
    const double threshold = fixed_threshold >= 0 ? fixed_threshold : m.f1_threshold;
    thresholds[bench.name] = {{"threshold", threshold},
                              {"rule", fixed_threshold >= 0 ? "given" : "f1-optimal"},
                              {"f1", m.best_f1}};
    if (FLAGS_write_masks) {
      const fs::path dir = fs::path(out) / "masks" / bench.name;
      fs::create_directories(dir);
      for (const auto& [name, scores] : kept) {
        cv::Mat mask;
        cv::compare(scores, threshold, mask, cv::CMP_GE);  // 255 = anomaly
        eval::WriteRgbPng((dir / (name + ".png")).string(), mask);
      }
    }
  }
  if (!writer) return 0;
  eval::WriteMetricsReport(out + "/metrics.md", out + "/metrics.json", rows);
  if (!curves.empty()) eval::WriteRgbPng(out + "/pr_curves.png", eval::RenderPrCurves(curves));
  model_io::WriteJsonFile(out + "/threshold.json", thresholds);
  std::cout << eval::MetricsMarkdown(rows);
  std::cerr << "flowclas_eval: metrics, PR curves, histograms and examples in " << out << "\n";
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
