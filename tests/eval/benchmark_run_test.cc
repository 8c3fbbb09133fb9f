#include "eval/benchmark_run.h"

#include <gtest/gtest.h>

#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <map>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "eval/benchmark_export.h"
#include "eval/exact_metrics.h"
#include "tests/eval/eval_test_util.h"
#include "tests/file_bytes.h"

namespace flowclas::eval {
namespace {

namespace fs = std::filesystem;

// Frame i of a tiny benchmark: 12 x 16, an anomaly square (label 1) whose red channel is
// brighter on average than the inliers' (label 0), a void top row (255), seeded noise.
BenchmarkFrame SyntheticFrame(int64_t i) {
  cv::RNG rng(1000 + i);
  BenchmarkFrame f{"frame" + std::to_string(i), cv::Mat(12, 16, CV_8UC3),
                   cv::Mat(12, 16, CV_8UC1, cv::Scalar(kInlierLabel))};
  rng.fill(f.image, cv::RNG::UNIFORM, 0, 160);
  const cv::Rect square(4 + i % 3, 3, 5, 5);
  for (int y = square.y; y < square.br().y; ++y)
    for (int x = square.x; x < square.br().x; ++x)
      f.image.at<cv::Vec3b>(y, x)[0] = rng.uniform(100, 256);
  f.labels(square).setTo(kAnomalyLabel);
  f.labels.row(0).setTo(kVoidLabel);
  return f;
}

// The fake model: the red channel in [0, 1].
cv::Mat RedScore(const cv::Mat& image) {
  cv::Mat red, scores;
  cv::extractChannel(image, red, 0);
  red.convertTo(scores, CV_32F, 1.0 / 255);
  return scores;
}

Benchmark SyntheticBenchmark(const std::string& name, const std::string& spec, int64_t frames) {
  return {name, spec, frames, SyntheticFrame};
}

// Every file under `dir`, by its path relative to `dir`, with its bytes.
std::map<std::string, std::string> FilesUnder(const fs::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file())
      files[fs::relative(e.path(), dir).string()] = ::flowclas::testing::ReadBytes(e.path());
  return files;
}

nlohmann::json ReadJson(const fs::path& path) {
  return nlohmann::json::parse(::flowclas::testing::ReadBytes(path));
}

TEST(BenchmarkRun, WritesTheReportFiguresThresholdsMasksAndExports) {
  const fs::path dir = testing::FreshDir("run");
  BenchmarkRunOptions options{.out = (dir / "eval").string(),
                              .examples = 2,
                              .write_masks = true,
                              .smiyc_root = (dir / "smiyc").string(),
                              .fishyscapes_root = (dir / "fishy").string()};
  std::vector<std::string> told;
  options.on_benchmark = [&](const std::string& b, int64_t n) {
    told.push_back(b + " " + std::to_string(n));
  };
  options.on_frame = [&](int64_t i, int64_t n) {
    told.push_back(std::to_string(i) + "/" + std::to_string(n));
  };
  options.on_note = [&](const std::string& line) { told.push_back(line); };
  std::vector<std::string> scored;
  const std::vector<DatasetMetrics> rows = RunBenchmarks(
      {SyntheticBenchmark("road", "smiyc_anomaly:DIR", 3),
       SyntheticBenchmark("plain", "synthetic,size=2:test", 2)},
      [&](const std::string& benchmark, const BenchmarkFrame& f) {
        scored.push_back(benchmark + "/" + f.name);
        return RedScore(f.image);
      },
      options);

  EXPECT_EQ(scored, (std::vector<std::string>{"road/frame0", "road/frame1", "road/frame2",
                                              "plain/frame0", "plain/frame1"}));
  EXPECT_EQ(told, (std::vector<std::string>{
                      "road 3", "0/3", "1/3", "2/3", "plain 2",
                      "plain: not a SMIYC benchmark (smiyc_anomaly, smiyc_obstacle), no SMIYC "
                      "export",
                      "0/2", "1/2"}));
  ASSERT_EQ(rows.size(), 2u);
  // The metrics are those of the frames' scores and labels, added in frame order.
  ExactMetrics road;
  for (int64_t i = 0; i < 3; ++i) {
    const BenchmarkFrame f = SyntheticFrame(i);
    road.Add(RedScore(f.image), f.labels);
  }
  const PixelMetrics expected = road.Compute();
  EXPECT_EQ(rows[0].dataset, "road");
  ASSERT_TRUE(rows[0].metrics.defined()) << rows[0].metrics.problem;
  EXPECT_EQ(rows[0].metrics.mode, "exact");
  EXPECT_EQ(rows[0].metrics.auprc, expected.auprc);
  EXPECT_EQ(rows[0].metrics.counts.anomaly, expected.counts.anomaly);
  EXPECT_EQ(rows[1].dataset, "plain");

  const fs::path out = dir / "eval";
  for (const char* file :
       {"metrics.json", "metrics.md", "pr_curves.png", "road_histogram.png", "plain_histogram.png",
        "examples/road_frame0.png", "examples/road_frame1.png", "examples/plain_frame1.png"})
    EXPECT_TRUE(fs::is_regular_file(out / file)) << file;
  EXPECT_FALSE(fs::exists(out / "examples/road_frame2.png"));  // only the first two
  EXPECT_EQ(ReadJson(out / "metrics.json"), MetricsJson(rows));

  const nlohmann::json thresholds = ReadJson(out / "threshold.json");
  for (const DatasetMetrics& row : rows) {
    const nlohmann::json& t = thresholds.at(row.dataset);
    EXPECT_EQ(t.at("rule"), "f1-optimal");
    EXPECT_EQ(t.at("threshold").get<double>(), row.metrics.f1_threshold);
    EXPECT_EQ(t.at("f1").get<double>(), row.metrics.best_f1);
  }
  // The masks: 255 where the score reaches the benchmark's threshold.
  for (int64_t i = 0; i < 3; ++i) {
    const BenchmarkFrame f = SyntheticFrame(i);
    const cv::Mat mask =
        cv::imread((out / "masks/road" / (f.name + ".png")).string(), cv::IMREAD_UNCHANGED);
    ASSERT_FALSE(mask.empty()) << f.name;
    cv::Mat want;
    cv::compare(RedScore(f.image), rows[0].metrics.f1_threshold, want, cv::CMP_GE);
    EXPECT_EQ(cv::norm(mask, want, cv::NORM_INF), 0.0) << f.name;
    EXPECT_TRUE(fs::is_regular_file(SmiycFramePath((dir / "smiyc").string(), "flowclas",
                                                   SmiycSubmissionDataset(SmiycTrackKind::kAnomaly),
                                                   f.name)));
    EXPECT_TRUE(fs::is_regular_file(FishyscapesFramePath((dir / "fishy/road").string(), f.name)));
  }
  EXPECT_TRUE(fs::is_regular_file(dir / "fishy/plain/frame1_anomaly.npy"));
  EXPECT_EQ(FilesUnder(dir / "smiyc").size(), 3u);  // "plain" is no SMIYC benchmark
}

TEST(BenchmarkRun, AGivenThresholdAndBinnedMetrics) {
  const fs::path dir = testing::FreshDir("run");
  const std::vector<DatasetMetrics> rows =
      RunBenchmarks({SyntheticBenchmark("b", "synthetic:test", 2)},
                    [](const std::string&, const BenchmarkFrame& f) { return RedScore(f.image); },
                    {.out = dir.string(),
                     .mode = MetricsMode::kBinned,
                     .examples = 0,
                     .threshold = 0.5,
                     .write_masks = true});
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_EQ(rows[0].metrics.mode, "binned");
  const nlohmann::json t = ReadJson(dir / "threshold.json").at("b");
  EXPECT_EQ(t.at("rule"), "given");
  EXPECT_EQ(t.at("threshold").get<double>(), 0.5);
  EXPECT_TRUE(fs::is_regular_file(dir / "masks/b/frame1.png"));
  EXPECT_TRUE(fs::is_empty(dir / "examples"));
}

// A gather over two simulated ranks (threads): each call waits for the other rank's, rank 0
// gets both byte strings in rank order. A rank left waiting over a minute throws, so that a
// broken run fails instead of hanging.
class TwoRankGather {
 public:
  std::vector<std::string> Gather(int rank, const std::string& mine) {
    std::unique_lock<std::mutex> lock(mutex_);
    const int64_t round = round_;
    bytes_[rank] = mine;
    ++calls_[rank];
    if (++arrived_ == 2) {
      arrived_ = 0;
      ++round_;
      gathered_ = {bytes_[0], bytes_[1]};
      done_.notify_all();
    } else if (!done_.wait_for(lock, std::chrono::minutes(1), [&] { return round_ != round; })) {
      throw std::runtime_error("TwoRankGather: the other rank never came");
    }
    return rank == 0 ? gathered_ : std::vector<std::string>{};
  }
  int calls(int rank) const { return calls_[rank]; }

 private:
  std::mutex mutex_;
  std::condition_variable done_;
  int64_t round_ = 0;
  int arrived_ = 0;
  int calls_[2] = {0, 0};
  std::string bytes_[2];
  std::vector<std::string> gathered_;
};

TEST(BenchmarkRun, TwoRanksWriteWhatOneRankWrites) {
  const fs::path dir = testing::FreshDir("run");
  // 5 frames: rank 1 scores frames 1 and 3, the last round leaves it without one; 3 examples:
  // rank 0 reads frame 1 again for its heatmap.
  const std::vector<Benchmark> benchmarks = {SyntheticBenchmark("a", "smiyc_obstacle:DIR", 5),
                                             SyntheticBenchmark("b", "synthetic:test", 4)};
  auto options_in = [&](const std::string& run) {
    return BenchmarkRunOptions{.out = (dir / run / "eval").string(),
                               .examples = 3,
                               .write_masks = true,
                               .smiyc_root = (dir / run / "smiyc").string(),
                               .fishyscapes_root = (dir / run / "fishy").string()};
  };
  auto score = [](const std::string&, const BenchmarkFrame& f) { return RedScore(f.image); };
  const std::vector<DatasetMetrics> one = RunBenchmarks(benchmarks, score, options_in("one"));

  TwoRankGather gather;
  std::vector<DatasetMetrics> ranks_rows[2];
  std::vector<std::string> ranks_scored[2];
  std::string ranks_error[2];  // a rank's exception, caught: a thread may not end in one
  auto rank = [&](int r) {
    BenchmarkRunOptions options = options_in(r == 0 ? "two" : "rank1");
    options.ranks = {r, 2, [&, r](const std::string& mine) { return gather.Gather(r, mine); }};
    try {
      ranks_rows[r] = RunBenchmarks(
          benchmarks,
          [&, r](const std::string& benchmark, const BenchmarkFrame& f) {
            ranks_scored[r].push_back(benchmark + "/" + f.name);
            return RedScore(f.image);
          },
          options);
    } catch (const std::exception& e) {
      ranks_error[r] = e.what();
    }
  };
  std::thread rank1(rank, 1);
  rank(0);
  rank1.join();
  ASSERT_EQ(ranks_error[0], "");
  ASSERT_EQ(ranks_error[1], "");

  EXPECT_EQ(ranks_scored[0],
            (std::vector<std::string>{"a/frame0", "a/frame2", "a/frame4", "b/frame0", "b/frame2"}));
  EXPECT_EQ(ranks_scored[1],
            (std::vector<std::string>{"a/frame1", "a/frame3", "b/frame1", "b/frame3"}));
  EXPECT_EQ(gather.calls(0), 5);  // 3 rounds of "a", 2 of "b", on both ranks
  EXPECT_EQ(gather.calls(1), 5);
  EXPECT_EQ(MetricsJson(ranks_rows[0]), MetricsJson(one));
  EXPECT_TRUE(ranks_rows[1].empty());
  EXPECT_FALSE(fs::exists(dir / "rank1"));  // rank 1 writes nothing
  const std::map<std::string, std::string> files = FilesUnder(dir / "one");
  EXPECT_EQ(files.size(), 35u);  // 6 report files, 6 examples, 9 masks, 5 SMIYC, 9 .npy
  EXPECT_EQ(FilesUnder(dir / "two"), files);
}

TEST(BenchmarkRun, ABenchmarkWithoutLabelsFailsBeforeAnyWork) {
  const fs::path dir = testing::FreshDir("run");
  const Benchmark unlabelled{"photos", "photos/", 2, [](int64_t i) {
                               BenchmarkFrame f = SyntheticFrame(i);
                               f.labels = cv::Mat();
                               return f;
                             }};
  int scored = 0;
  auto score = [&](const std::string&, const BenchmarkFrame& f) {
    ++scored;
    return RedScore(f.image);
  };
  const BenchmarkRunOptions options{.out = (dir / "eval").string()};
  try {
    RunBenchmarks({SyntheticBenchmark("b", "synthetic:test", 2), unlabelled}, score, options);
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "photos/: not a benchmark with pixel labels");
  }
  EXPECT_EQ(scored, 0);
  EXPECT_FALSE(fs::exists(dir / "eval"));
  EXPECT_THROW(RunBenchmarks({SyntheticBenchmark("b", "synthetic:test", 0)}, score, options),
               std::invalid_argument);
  BenchmarkRunOptions no_gather = options;
  no_gather.ranks = {0, 2, nullptr};
  EXPECT_THROW(RunBenchmarks({SyntheticBenchmark("b", "synthetic:test", 2)}, score, no_gather),
               std::invalid_argument);
}

TEST(BenchmarkRun, BenchmarkListNames) {
  const std::vector<BenchmarkName> list = ParseBenchmarkList(
      "fs=fishyscapes_static:DIR;;synthetic,size=6:test;smiyc_anomaly:D;synthetic:x");
  ASSERT_EQ(list.size(), 4u);
  EXPECT_EQ(list[0].name, "fs");
  EXPECT_EQ(list[0].spec, "fishyscapes_static:DIR");
  EXPECT_EQ(list[1].name, "synthetic");  // '=' inside the spec's options names nothing
  EXPECT_EQ(list[1].spec, "synthetic,size=6:test");
  EXPECT_EQ(list[2].name, "smiyc_anomaly");
  EXPECT_EQ(list[3].name, "synthetic_3");  // a name taken already
  EXPECT_THROW(ParseBenchmarkList(";"), std::invalid_argument);
  EXPECT_THROW(ParseBenchmarkList("a=synthetic:test;nope="), std::invalid_argument);  // no spec
}

TEST(BenchmarkRun, MetricsModeNames) {
  EXPECT_EQ(ParseEnum<MetricsMode>("binned"), MetricsMode::kBinned);
  EXPECT_STREQ(NameOf(MetricsMode::kExact), "exact");
  try {
    ParseEnum<MetricsMode>("streaming");
    ADD_FAILURE() << "no error";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "unknown value 'streaming' (valid: exact, binned)");
  }
}

}  // namespace
}  // namespace flowclas::eval
