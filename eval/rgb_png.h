#ifndef FLOWCLAS_EVAL_RGB_PNG_H_
#define FLOWCLAS_EVAL_RGB_PNG_H_

// Saving the pictures of this library (RGB, the project's image convention) as PNG.
//
//   WriteRgbPng("report/pr_curve.png", RenderPrCurve(metrics, "FS Static"));
//
// CV_8UC3 is taken as RGB (converted to OpenCV's BGR for encoding), CV_8UC1 as gray. The file is
// written atomically (graph/atomic_file.h); errors are std::runtime_error starting with the path.

#include <string>

#include <opencv2/core.hpp>

namespace flowclas::eval {

void WriteRgbPng(const std::string& path, const cv::Mat& image);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_RGB_PNG_H_
