#include "eval/benchmark_run.h"

#include <cstring>
#include <filesystem>
#include <sstream>
#include <stdexcept>
#include <utility>

#include <nlohmann/json.hpp>

#include "eval/benchmark_export.h"
#include "eval/binned_metrics.h"
#include "eval/exact_metrics.h"
#include "eval/heatmap.h"
#include "eval/pr_curve_plot.h"
#include "eval/rgb_png.h"
#include "eval/score_histogram.h"
#include "graph/atomic_file.h"

namespace flowclas::eval {
namespace {

namespace fs = std::filesystem;

// "smiyc_anomaly:DIR" -> "smiyc_anomaly": the text before a spec's first ',' or ':'.
std::string SpecKind(const std::string& spec) { return spec.substr(0, spec.find_first_of(",:")); }

// One scored frame, and the bytes it travels to rank 0 as: the name, the size, the CV_32F
// scores and the CV_8U labels.
struct ScoredFrame {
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

std::string PackFrame(const ScoredFrame& f) {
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

ScoredFrame UnpackFrame(const std::string& in) {
  size_t at = 0;
  ScoredFrame f;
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

void Note(const BenchmarkRunOptions& options, const std::string& line) {
  if (options.on_note) options.on_note(line);
}

// What rank 0 gathers over one benchmark's frames, and the files written from it.
class BenchmarkOutputs {
 public:
  BenchmarkOutputs(const Benchmark& bench, const BenchmarkRunOptions& options)
      : bench_(bench), options_(options) {
    if (options.smiyc_root.empty()) return;
    // The SMIYC folder follows the benchmark's naming, not ours (benchmark_export.h).
    const std::string kind = SpecKind(bench.spec);
    if (kind == "smiyc_anomaly" || kind == "smiyc_obstacle")
      smiyc_dataset_ = SmiycSubmissionDataset(kind == "smiyc_anomaly" ? SmiycTrackKind::kAnomaly
                                                                      : SmiycTrackKind::kObstacle);
    else
      Note(options,
           bench.name + ": not a SMIYC benchmark (smiyc_anomaly, smiyc_obstacle), no SMIYC export");
  }

  // Frame i, in frame order; `image` is empty when another rank scored it.
  void Add(int64_t i, const ScoredFrame& f, const cv::Mat& image) {
    const std::string frame = bench_.name + "/" + f.name;
    if (options_.mode == MetricsMode::kExact)
      exact_.Add(f.scores, f.labels, frame);
    else
      binned_.Add(f.scores, f.labels, frame);
    histogram_.Add(f.scores, f.labels, frame);
    if (i < options_.examples)
      WriteRgbPng(
          (fs::path(options_.out) / "examples" / (bench_.name + "_" + f.name + ".png")).string(),
          RenderHeatmapOverlay(image.empty() ? bench_.read(i).image : image, f.scores, f.labels));
    if (!smiyc_dataset_.empty())
      WriteSmiycFrame(options_.smiyc_root, options_.smiyc_method, smiyc_dataset_, f.name, f.scores);
    if (!options_.fishyscapes_root.empty())
      WriteFishyscapesFrame((fs::path(options_.fishyscapes_root) / bench_.name).string(), f.name,
                            f.scores);
    if (options_.write_masks) kept_.emplace_back(f.name, f.scores);
    if (options_.on_frame) options_.on_frame(i, bench_.frames);
  }

  // The metrics, the histogram, the masks and the benchmark's entry of threshold.json.
  DatasetMetrics Finish(nlohmann::json* thresholds) {
    const PixelMetrics m =
        options_.mode == MetricsMode::kExact ? exact_.Compute() : binned_.Compute();
    if (!m.defined()) Note(options_, bench_.name + ": " + m.problem);
    WriteRgbPng((fs::path(options_.out) / (bench_.name + "_histogram.png")).string(),
                RenderScoreHistogram(histogram_, {.title = bench_.name + ": anomaly scores"}));
    const double threshold = options_.threshold.value_or(m.f1_threshold);
    (*thresholds)[bench_.name] = {{"threshold", threshold},
                                  {"rule", options_.threshold ? "given" : "f1-optimal"},
                                  {"f1", m.best_f1}};
    if (options_.write_masks) WriteMasks(threshold);
    return {bench_.name, m};
  }

 private:
  void WriteMasks(double threshold) const {
    const fs::path dir = fs::path(options_.out) / "masks" / bench_.name;
    fs::create_directories(dir);
    for (const auto& [name, scores] : kept_) {
      cv::Mat mask;
      cv::compare(scores, threshold, mask, cv::CMP_GE);  // 255 = anomaly
      WriteRgbPng((dir / (name + ".png")).string(), mask);
    }
  }

  const Benchmark& bench_;
  const BenchmarkRunOptions& options_;
  std::string smiyc_dataset_;  // the SMIYC export's dataset folder; empty: no export
  ExactMetrics exact_;
  BinnedMetrics binned_;
  ScoreHistogram histogram_;
  std::vector<std::pair<std::string, cv::Mat>> kept_;  // scores, for the masks
};

// One benchmark, in rounds over the ranks (benchmark_run.h); its row on rank 0, none elsewhere.
std::optional<DatasetMetrics> RunBenchmark(const Benchmark& bench, const ScoreFrame& score,
                                           const BenchmarkRunOptions& options,
                                           nlohmann::json* thresholds) {
  const RankGroup& ranks = options.ranks;
  const bool writer = ranks.rank == 0;
  std::optional<BenchmarkOutputs> outputs;
  if (writer) {
    if (options.on_benchmark) options.on_benchmark(bench.name, bench.frames);
    outputs.emplace(bench, options);
  }
  for (int64_t round = 0; round * ranks.size < bench.frames; ++round) {
    const int64_t first = round * ranks.size, mine = first + ranks.rank;
    ScoredFrame f;
    cv::Mat image;
    if (mine < bench.frames) {
      const BenchmarkFrame frame = bench.read(mine);
      f = {frame.name, score(bench.name, frame), frame.labels};
      image = frame.image;
    }
    if (ranks.size == 1) {
      outputs->Add(mine, f, image);
      continue;
    }
    const std::vector<std::string> gathered =
        ranks.gather_to_root(mine < bench.frames ? PackFrame(f) : "");
    for (int r = 0; writer && r < ranks.size && first + r < bench.frames; ++r)
      outputs->Add(first + r, UnpackFrame(gathered[r]), r == 0 ? image : cv::Mat());
  }
  if (!writer) return std::nullopt;
  return outputs->Finish(thresholds);
}

// Every benchmark opened before the long work, so that a bad one fails at once.
void CheckRun(const std::vector<Benchmark>& benchmarks, const BenchmarkRunOptions& options) {
  const RankGroup& ranks = options.ranks;
  if (ranks.size < 1 || ranks.rank < 0 || ranks.rank >= ranks.size)
    throw std::invalid_argument("RunBenchmarks: rank " + std::to_string(ranks.rank) + " of " +
                                std::to_string(ranks.size));
  if (ranks.size > 1 && !ranks.gather_to_root)
    throw std::invalid_argument("RunBenchmarks: " + std::to_string(ranks.size) +
                                " ranks and no gather_to_root");
  for (const Benchmark& b : benchmarks) {
    if (b.frames < 1) throw std::invalid_argument(b.spec + ": no frames");
    if (b.read(0).labels.empty())
      throw std::invalid_argument(b.spec + ": not a benchmark with pixel labels");
  }
}

}  // namespace

std::vector<BenchmarkName> ParseBenchmarkList(const std::string& list) {
  std::vector<BenchmarkName> out;
  std::stringstream ss(list);
  for (std::string item; std::getline(ss, item, ';');) {
    if (item.empty()) continue;
    size_t eq = item.find('=');
    if (eq != std::string::npos && eq > item.find_first_of(",:")) eq = std::string::npos;
    const std::string spec = eq == std::string::npos ? item : item.substr(eq + 1);
    if (spec.empty()) throw std::invalid_argument("benchmark '" + item + "' names no dataset spec");
    std::string name = eq == std::string::npos ? SpecKind(spec) : item.substr(0, eq);
    for (const BenchmarkName& b : out)
      if (b.name == name) name += "_" + std::to_string(out.size());
    out.push_back({name, spec});
  }
  if (out.empty()) throw std::invalid_argument("no benchmark given");
  return out;
}

std::vector<DatasetMetrics> RunBenchmarks(const std::vector<Benchmark>& benchmarks,
                                          const ScoreFrame& score,
                                          const BenchmarkRunOptions& options) {
  CheckRun(benchmarks, options);
  const bool writer = options.ranks.rank == 0;
  if (writer) fs::create_directories(fs::path(options.out) / "examples");
  std::vector<DatasetMetrics> rows;
  nlohmann::json thresholds;
  for (const Benchmark& bench : benchmarks)
    if (std::optional<DatasetMetrics> row = RunBenchmark(bench, score, options, &thresholds))
      rows.push_back(*row);
  if (!writer) return {};
  const std::string out = options.out;
  WriteMetricsReport(out + "/metrics.md", out + "/metrics.json", rows);
  std::vector<PrSeries> curves;
  for (const DatasetMetrics& row : rows)
    if (row.metrics.defined()) curves.push_back({row.dataset, row.metrics});
  if (!curves.empty()) WriteRgbPng(out + "/pr_curves.png", RenderPrCurves(curves));
  WriteFileAtomically(out + "/threshold.json", thresholds.dump(2) + "\n");
  return rows;
}

}  // namespace flowclas::eval
