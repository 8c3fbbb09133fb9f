#ifndef FLOWCLAS_EVAL_HDF5_IO_H_
#define FLOWCLAS_EVAL_HDF5_IO_H_

// HDF5 output of a float map as IEEE half precision, gzip-compressed: the file format of the
// SegmentMeIfYouCan benchmark, whose evaluation reads `h5py.File(path)['value'][()]` per frame.
//
//   WriteHdf5Float16("out/anomaly_p/flowclas/ObstacleTrack-all/validation_1.hdf5", scores);
//   >>> h5py.File("....hdf5")["value"].dtype          # float16, shape (H, W)
//
// The float16 type is built as h5py builds it (a copy of IEEE F32LE with fields 15/10/5/0/10,
// size 2, exponent bias 15), so h5py reads it back as numpy float16; values are rounded to
// nearest-even (cv::Mat::convertTo to CV_16F); finite scores above 65504 become +inf. The dataset
// is chunked by rows (about 1 MB per chunk) for gzip, and carries no timestamps, so a file is a
// function of the scores alone. Written to "<path>.tmp" and renamed.
// Errors are std::runtime_error starting with the path.

#include <string>

#include <opencv2/core.hpp>

namespace flowclas::eval {

struct Hdf5WriteOptions {
  std::string dataset = "value";
  int gzip_level = 6;  // 0..9
};

void WriteHdf5Float16(const std::string& path, const cv::Mat& map,
                      const Hdf5WriteOptions& options = {});

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_HDF5_IO_H_
