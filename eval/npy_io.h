#ifndef FLOWCLAS_EVAL_NPY_IO_H_
#define FLOWCLAS_EVAL_NPY_IO_H_

// NumPy .npy files for float score maps, so Python users can `np.load` what the C++ tools write
// (and hand maps back).
//
//   WriteNpy("out/frame_0001.npy", scores);    // CV_32FC1 H x W -> '<f4', shape (H, W)
//   cv::Mat s = ReadNpy("out/frame_0001.npy");  // CV_32FC1 again
//   >>> np.load("out/frame_0001.npy").shape     # (H, W), dtype float32
//
// Format (NumPy format version 1.0): the magic "\x93NUMPY", version bytes 1 0, a little-endian
// uint16 header length, an ASCII dict header
//   {'descr': '<f4', 'fortran_order': False, 'shape': (H, W), }
// padded with spaces and a final '\n' so the data starts on a multiple of 64 bytes, then the raw
// values in C order.
//
// ReadNpy accepts versions 1.0 to 3.0, C order, dtypes '<f4' and '<f8' (converted to float) and
// shapes (H, W), (N,) (read as 1 x N) and (1, H, W). Anything else throws std::runtime_error
// naming the file and what is wrong. WriteNpy writes to "<path>.tmp" and renames, so an
// interrupted write never leaves a truncated file under the final name.

#include <string>

#include <opencv2/core.hpp>

namespace flowclas::eval {

void WriteNpy(const std::string& path, const cv::Mat& map);
cv::Mat ReadNpy(const std::string& path);
// The same from the file's bytes; `name` is used in error messages.
cv::Mat ParseNpy(const std::string& bytes, const std::string& name);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_NPY_IO_H_
