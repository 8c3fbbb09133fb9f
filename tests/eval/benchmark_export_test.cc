#include "eval/benchmark_export.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <stdexcept>

#include "eval/npy_io.h"
#include "tests/eval/eval_test_util.h"

namespace flowclas::eval {
namespace {

TEST(BenchmarkExport, SmiycLayout) {
  EXPECT_EQ(SmiycFramePath("/out", "flowclas", "ObstacleTrack-validation", "validation_12"),
            "/out/anomaly_p/flowclas/ObstacleTrack-validation/validation_12.hdf5");
  const std::string dir = testing::FreshDir("export");
  const std::string path = WriteSmiycFrame(dir, "m", "AnomalyTrack-validation", "f0",
                                           cv::Mat(2, 3, CV_32FC1, cv::Scalar(0.5)));
  EXPECT_TRUE(std::filesystem::is_regular_file(path));
  EXPECT_THROW(SmiycFramePath("/out", "a/b", "d", "f"), std::invalid_argument);
}

// The benchmark's own template, road_anomaly_benchmark/evaluation.py:
//   DIR_OUTPUTS / "anomaly_p/{method_name}/{dset_name}/{fid}.hdf5"
// with dset_name the persistence name of the track's frames (datasets/tracks.py).
std::string BenchmarkTemplate(const std::string& outputs, const std::string& method_name,
                              const std::string& dset_name, const std::string& fid) {
  std::string t = outputs + "/anomaly_p/{method_name}/{dset_name}/{fid}.hdf5";
  for (const auto& [key, value] : {std::pair<std::string, std::string>{"{method_name}", method_name},
                                   {"{dset_name}", dset_name},
                                   {"{fid}", fid}})
    t.replace(t.find(key), key.size(), value);
  return t;
}

TEST(BenchmarkExport, SmiycPathsAreWhatTheBenchmarkReads) {
  EXPECT_EQ(SmiycSubmissionDataset(SmiycTrackKind::kAnomaly), "AnomalyTrack-all");
  EXPECT_EQ(SmiycSubmissionDataset(SmiycTrackKind::kObstacle), "ObstacleTrack-all");
  for (const auto& [track, fid] : {std::pair{SmiycTrackKind::kAnomaly, "validation0003"},
                                   std::pair{SmiycTrackKind::kObstacle, "validation_12"},
                                   std::pair{SmiycTrackKind::kObstacle, "snowstorm1_00_16_02.578"}}) {
    const std::string dset = SmiycSubmissionDataset(track);
    EXPECT_EQ(SmiycFramePath("/out", "FlowCLAS-v1", dset, fid),
              BenchmarkTemplate("/out", "FlowCLAS-v1", dset, fid));
  }
}

TEST(BenchmarkExport, FishyscapesAnomalyNpy) {
  const std::string dir = testing::FreshDir("export");
  EXPECT_EQ(FishyscapesFramePath("/out/fs", "0007"), "/out/fs/0007_anomaly.npy");
  cv::Mat scores(2, 3, CV_32FC1, cv::Scalar(0.25));
  const std::string path = WriteFishyscapesFrame(dir + "/fs", "0007", scores);
  EXPECT_EQ(path, dir + "/fs/0007_anomaly.npy");
  EXPECT_EQ(cv::norm(ReadNpy(path), scores, cv::NORM_INF), 0.0);  // the float bits, copied
}

}  // namespace
}  // namespace flowclas::eval
