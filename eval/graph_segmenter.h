#ifndef FLOWCLAS_EVAL_GRAPH_SEGMENTER_H_
#define FLOWCLAS_EVAL_GRAPH_SEGMENTER_H_

// The built-in class-agnostic segmenter: the default mask source for score smoothing when no
// SAM masks are given. Felzenszwalb-Huttenlocher graph-based segmentation (OpenCV contrib,
// cv::ximgproc::segmentation::createGraphSegmentation) cuts the image into regions of similar
// colour; every region is one mask. The regions partition the image, so their order does not
// matter (no predicted IoU) and they are returned as one region map rather than one full-size
// mask each.
//
//   cv::Mat regions = SegmentClassAgnostic(rgb);          // CV_32SC1, ids 0..n-1
//   SmoothScoresWithRegions(regions, &scores);
//   // or, masks from files when a path is given, the segmenter otherwise:
//   SmoothScoresFromMasksOrSegments(mask_path, rgb, &scores);
//
// SAM masks follow objects far better; this is the dependency-free stand-in (the paper's
// smoothing uses SAM 2.1-L automatic masks).

#include <string>

#include <opencv2/core.hpp>

#include "eval/mask_smoothing.h"

namespace flowclas::eval {

struct GraphSegmenterOptions {
  double sigma = 0.8;  // Gaussian pre-smoothing of the image
  float k = 500.0f;    // scale of the merge threshold: larger -> larger regions
  int min_size = 200;  // regions smaller than this (pixels) are merged into a neighbour
};

// Region ids (CV_32SC1) of an 8-bit image with 1 or 3 channels; std::invalid_argument otherwise.
cv::Mat SegmentClassAgnostic(const cv::Mat& image, const GraphSegmenterOptions& options = {});

// ReadMasks(mask_path) + SmoothScoresWithMasks when mask_path is non-empty, else
// SegmentClassAgnostic(image) + SmoothScoresWithRegions.
void SmoothScoresFromMasksOrSegments(const std::string& mask_path, const cv::Mat& image,
                                     cv::Mat* scores, const GraphSegmenterOptions& segmenter = {},
                                     const MaskSmoothingOptions& smoothing = {});

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_GRAPH_SEGMENTER_H_
