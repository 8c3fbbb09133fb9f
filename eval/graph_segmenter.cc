#include "eval/graph_segmenter.h"

#include <stdexcept>

#include <opencv2/ximgproc/segmentation.hpp>

#include "eval/mask_io.h"

namespace flowclas::eval {

cv::Mat SegmentClassAgnostic(const cv::Mat& image, const GraphSegmenterOptions& options) {
  if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
    throw std::invalid_argument(
        "SegmentClassAgnostic: needs a non-empty 8-bit image with 1 or 3 channels");
  }
  cv::Ptr<cv::ximgproc::segmentation::GraphSegmentation> segmenter =
      cv::ximgproc::segmentation::createGraphSegmentation(options.sigma, options.k,
                                                          options.min_size);
  cv::Mat regions;
  segmenter->processImage(image, regions);
  return regions;
}

void SmoothScoresFromMasksOrSegments(const std::string& mask_path, const cv::Mat& image,
                                     cv::Mat* scores, const GraphSegmenterOptions& segmenter,
                                     const MaskSmoothingOptions& smoothing) {
  if (!mask_path.empty()) {
    SmoothScoresWithMasks(ReadMasks(mask_path), scores, smoothing);
    return;
  }
  if (scores == nullptr || image.size() != scores->size()) {
    throw std::invalid_argument(
        "SmoothScoresFromMasksOrSegments: image and score map sizes differ");
  }
  SmoothScoresWithRegions(SegmentClassAgnostic(image, segmenter), scores, smoothing);
}

}  // namespace flowclas::eval
