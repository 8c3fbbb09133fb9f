#ifndef FLOWCLAS_EVAL_BENCHMARK_EXPORT_H_
#define FLOWCLAS_EVAL_BENCHMARK_EXPORT_H_

// Writing score maps where the public benchmarks' own evaluation code looks for them.
//
// SegmentMeIfYouCan (road-anomaly-benchmark): one HDF5 file per frame, dataset `value`, float16,
// gzip, at <root>/anomaly_p/<method>/<dataset>/<frame>.hdf5, e.g.
//   WriteSmiycFrame("/out", "flowclas", "AnomalyTrack-validation", "validation0000", scores);
//   -> /out/anomaly_p/flowclas/AnomalyTrack-validation/validation0000.hdf5
//
// Fishyscapes: one float32 .npy per frame named <name>_anomaly.npy, e.g.
//   WriteFishyscapesFrame("/out/fs_laf", "0001", scores);  -> /out/fs_laf/0001_anomaly.npy
//
// Higher score = more anomalous in both. Folders are created; files are written atomically.

#include <string>

#include <opencv2/core.hpp>

namespace flowclas::eval {

std::string SmiycFramePath(const std::string& root, const std::string& method,
                           const std::string& dataset, const std::string& frame);
std::string WriteSmiycFrame(const std::string& root, const std::string& method,
                            const std::string& dataset, const std::string& frame,
                            const cv::Mat& scores);

std::string FishyscapesFramePath(const std::string& dir, const std::string& name);
std::string WriteFishyscapesFrame(const std::string& dir, const std::string& name,
                                  const cv::Mat& scores);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_BENCHMARK_EXPORT_H_
