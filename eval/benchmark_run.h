#ifndef FLOWCLAS_EVAL_BENCHMARK_RUN_H_
#define FLOWCLAS_EVAL_BENCHMARK_RUN_H_

// A benchmark run: every frame of every benchmark scored, the pixel-level metrics per benchmark,
// and the files a person or a benchmark's own evaluation code reads. flowclas_eval is this run
// with a trained model as the scoring callback.
//
//   std::vector<Benchmark> benchmarks;
//   for (const BenchmarkName& b : ParseBenchmarkList("fs_static=fishyscapes_static:DIR"))
//     benchmarks.push_back({b.name, b.spec, frames, [&](int64_t i) { return ReadFrame(i); }});
//   std::vector<DatasetMetrics> rows = RunBenchmarks(
//       benchmarks, [&](const std::string& benchmark, const BenchmarkFrame& f) {
//         return Score(f.image);                      // CV_32FC1, the image's size
//       },
//       {.out = "runs/latest/eval", .mode = MetricsMode::kBinned});
//
// What it writes into `out` (rank 0 only), per benchmark B and frame F (F: the frame's name):
//   metrics.json, metrics.md        every benchmark's metrics and pixel counts (metrics_report.h)
//   pr_curves.png                   the PR curves of the benchmarks whose metrics are defined
//   B_histogram.png                 inlier / anomaly score distributions (score_histogram.h)
//   examples/B_F.png                heatmap overlays of B's first `examples` frames (heatmap.h)
//   threshold.json                  {B: {"threshold", "rule": "given" | "f1-optimal", "f1"}}
//   masks/B/F.png                   with write_masks: 255 where score >= B's threshold, else 0
// and, outside `out`, the score maps in the benchmarks' own layouts (benchmark_export.h):
//   smiyc_root/anomaly_p/METHOD/{AnomalyTrack-all|ObstacleTrack-all}/F.hdf5
//                                   for the benchmarks of kind smiyc_anomaly / smiyc_obstacle
//   fishyscapes_root/B/F_anomaly.npy
// The metrics are exact (every score sorted, exact_metrics.h) or binned (5000 thresholds, O(bins)
// memory, binned_metrics.h). The threshold is `threshold` when given, else B's F1-optimal one.
//
// How ranks share the work: in round k rank r reads and scores frame k N + r of a benchmark (N
// ranks), then every rank hands its scored frame (name, scores, labels) to the gather callback,
// which brings them to rank 0 in rank order; rank 0 adds them in frame order, exactly as one
// process would, so every file is byte-identical at any N. Rank 0 alone writes and reports; the
// others return no rows. A round that leaves a rank without a frame still has it call the gather
// (with empty bytes), so every rank calls it equally often.
//
// Scores are any CV_32FC1 map, higher = more anomalous; labels follow pixel_labels.h (0 inlier,
// 1 anomaly, 255 void).

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "eval/metrics_report.h"
#include "graph/enum_names.h"

namespace flowclas::eval {

enum class MetricsMode { kExact, kBinned };

}  // namespace flowclas::eval

namespace flowclas {

template <>
struct EnumNames<eval::MetricsMode> {
  static constexpr NamedValue<eval::MetricsMode> kTable[] = {
      {eval::MetricsMode::kExact, "exact"}, {eval::MetricsMode::kBinned, "binned"}};
};

}  // namespace flowclas

namespace flowclas::eval {

// One benchmark of a list: the name its files carry and the dataset spec it reads.
struct BenchmarkName {
  std::string name;  // "fs_static"
  std::string spec;  // "fishyscapes_static:DIR" (data/dataset_spec.h)
};

// "[NAME=]SPEC;[NAME=]SPEC;...": NAME defaults to the spec's kind (the text before its first ','
// or ':'); '=' names a benchmark only when it comes before that, since spec options use '=' too
// ("synthetic,size=6:test" is named "synthetic"). A name already taken gets "_<index>" appended
// ("synthetic:a;synthetic:b" -> synthetic, synthetic_1). Empty items are skipped; a list with
// no benchmark throws std::invalid_argument.
std::vector<BenchmarkName> ParseBenchmarkList(const std::string& list);

struct BenchmarkFrame {
  std::string name;  // a file stem: names the frame's files
  cv::Mat image;     // CV_8UC3 RGB, what the scoring callback sees and the heatmaps show
  cv::Mat labels;    // CV_8UC1, the image's size
};

struct Benchmark {
  std::string name;
  std::string spec;  // its kind (smiyc_anomaly, smiyc_obstacle, ...) picks the SMIYC export
  int64_t frames = 0;
  // Frame i in [0, frames), on any rank, as often as asked (rank 0 reads a frame that another
  // rank scored again when it needs its image for a heatmap).
  std::function<BenchmarkFrame(int64_t i)> read;
};

// The score map of one frame of `benchmark`: CV_32FC1 at the frame's image size.
using ScoreFrame =
    std::function<cv::Mat(const std::string& benchmark, const BenchmarkFrame& frame)>;

// The processes that share a run (ranks 0..size-1; rank 0 writes).
struct RankGroup {
  int rank = 0;
  int size = 1;
  // Collective: every rank calls it with its bytes; rank 0 gets every rank's bytes in rank
  // order, the others an empty list. Not called when size == 1.
  std::function<std::vector<std::string>(const std::string& mine)> gather_to_root;
};

struct BenchmarkRunOptions {
  std::string out;  // the folder of metrics, figures, thresholds and masks (created)
  MetricsMode mode = MetricsMode::kExact;
  int examples = 4;                 // heatmap examples per benchmark
  std::optional<double> threshold;  // the masks' threshold; empty: the F1-optimal one
  bool write_masks = false;
  std::string smiyc_root;                 // non-empty: the SMIYC HDF5 export under it
  std::string smiyc_method = "flowclas";  // the method name (a folder) of that export
  std::string fishyscapes_root;           // non-empty: the Fishyscapes .npy export under it
  RankGroup ranks;
  // What a person is told, on rank 0 only; each may be empty. on_benchmark before a benchmark's
  // first frame, on_frame after frame i (0-based, in order) of its `frames` is added, on_note for
  // a problem that does not stop the run ("B: not a SMIYC benchmark ...", "B: no anomaly pixel").
  std::function<void(const std::string& benchmark, int64_t frames)> on_benchmark;
  std::function<void(int64_t i, int64_t frames)> on_frame;
  std::function<void(const std::string& line)> on_note;
};

// Runs `benchmarks` in order and writes what the header lists; returns one row per benchmark on
// rank 0 (metrics undefined when a benchmark lacks anomaly or inlier pixels), nothing elsewhere.
// Before any work, throws std::invalid_argument naming the spec of a benchmark with no frames or
// whose first frame has no labels.
std::vector<DatasetMetrics> RunBenchmarks(const std::vector<Benchmark>& benchmarks,
                                          const ScoreFrame& score,
                                          const BenchmarkRunOptions& options);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_BENCHMARK_RUN_H_
