#ifndef FLOWCLAS_EVAL_BENCHMARK_EXPORT_H_
#define FLOWCLAS_EVAL_BENCHMARK_EXPORT_H_

// Writing score maps where the public benchmarks' own evaluation code looks for them.
//
// SegmentMeIfYouCan (road-anomaly-benchmark): one HDF5 file per frame, dataset `value`, float16,
// gzip, where the benchmark's Evaluation reads it back: the template
//   {DIR_OUTPUTS}/anomaly_p/{method_name}/{dset_name}/{fid}.hdf5
// (road_anomaly_benchmark/evaluation.py). `dset_name` is not the split a user evaluates
// ("AnomalyTrack-validation", "ObstacleTrack-test", ...) but the frame's persistence name: every
// AnomalyTrack split hands out frames of 'AnomalyTrack-all', every ObstacleTrack split those of
// 'ObstacleTrack-all' (name_for_persistence in datasets/tracks.py). So one submission folder per
// track serves all its splits, and SmiycSubmissionDataset gives that name — never the name the
// user gave the benchmark on our command line. `fid` is the image's file stem in the release's
// images/ folder (AnomalyTrack "validation0000", ObstacleTrack "validation_12"); a renumbered copy
// (images/0.png, ...) yields stems the benchmark will not find.
//   WriteSmiycFrame("/out", "flowclas", SmiycSubmissionDataset(SmiycTrackKind::kAnomaly),
//                   "validation0000", scores);
//   -> /out/anomaly_p/flowclas/AnomalyTrack-all/validation0000.hdf5
//
// Fishyscapes has no public submission file format: its maintainers evaluate a submitted
// container on the hidden test data (bdl-benchmark), and its public validation sets are scored
// locally. The .npy export is this project's own format: one float32 map per frame named
// <name>_anomaly.npy, e.g.
//   WriteFishyscapesFrame("/out/fs_laf", "0001", scores);  -> /out/fs_laf/0001_anomaly.npy
//
// Higher score = more anomalous in both. Folders are created; files are written atomically.

#include <string>

#include <opencv2/core.hpp>

namespace flowclas::eval {

enum class SmiycTrackKind { kAnomaly, kObstacle };
// "AnomalyTrack-all" or "ObstacleTrack-all".
std::string SmiycSubmissionDataset(SmiycTrackKind track);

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
