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

TEST(BenchmarkExport, FishyscapesAnomalyNpy) {
  const std::string dir = testing::FreshDir("export");
  EXPECT_EQ(FishyscapesFramePath("/out/fs", "0007"), "/out/fs/0007_anomaly.npy");
  cv::Mat scores(2, 3, CV_32FC1, cv::Scalar(0.25));
  const std::string path = WriteFishyscapesFrame(dir + "/fs", "0007", scores);
  EXPECT_EQ(path, dir + "/fs/0007_anomaly.npy");
  EXPECT_EQ(cv::norm(ReadNpy(path), scores, cv::NORM_INF), 0.0);
}

}  // namespace
}  // namespace flowclas::eval
