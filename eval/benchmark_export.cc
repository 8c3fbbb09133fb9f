#include "eval/benchmark_export.h"

#include <filesystem>
#include <stdexcept>

#include "eval/hdf5_io.h"
#include "eval/npy_io.h"

namespace flowclas::eval {

namespace fs = std::filesystem;

namespace {

void CheckName(const std::string& what, const std::string& value) {
  if (value.empty() || value.find('/') != std::string::npos || value == "." || value == "..") {
    throw std::invalid_argument(what + " \"" + value + "\" must be a non-empty name without '/'");
  }
}

}  // namespace

std::string SmiycSubmissionDataset(SmiycTrackKind track) {
  return track == SmiycTrackKind::kAnomaly ? "AnomalyTrack-all" : "ObstacleTrack-all";
}

std::string SmiycFramePath(const std::string& root, const std::string& method,
                           const std::string& dataset, const std::string& frame) {
  CheckName("SMIYC method", method);
  CheckName("SMIYC dataset", dataset);
  CheckName("SMIYC frame", frame);
  return (fs::path(root) / "anomaly_p" / method / dataset / (frame + ".hdf5")).string();
}

std::string WriteSmiycFrame(const std::string& root, const std::string& method,
                            const std::string& dataset, const std::string& frame,
                            const cv::Mat& scores) {
  const std::string path = SmiycFramePath(root, method, dataset, frame);
  WriteHdf5Float16(path, scores);
  return path;
}

std::string FishyscapesFramePath(const std::string& dir, const std::string& name) {
  CheckName("Fishyscapes frame", name);
  return (fs::path(dir) / (name + "_anomaly.npy")).string();
}

std::string WriteFishyscapesFrame(const std::string& dir, const std::string& name,
                                  const cv::Mat& scores) {
  const std::string path = FishyscapesFramePath(dir, name);
  WriteNpy(path, scores);
  return path;
}

}  // namespace flowclas::eval
