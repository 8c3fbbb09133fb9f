#ifndef FLOWCLAS_DATA_LABEL_COLORS_H_
#define FLOWCLAS_DATA_LABEL_COLORS_H_

// Pictures of labels, for people: colourised label maps and contact sheets.
//
//   cv::Mat c = ColorizeSemantic(y_mix);   // Cityscapes palette, 254 cyan, 255 black
//   cv::Mat a = ColorizeAnomaly(y_test);   // 0 gray, 1 orange, 254 cyan, 255 black
//   cv::Mat sheet = MakeContactSheet({{mix, c, out, ColorizeSemantic(y_out)}}, 256);
//   WritePng("/tmp/sheet.png", sheet);     // image_io.h
//
// Colours of the special values: 254 (pasted outlier) = cyan (0, 255, 255; magenta would be confused with Cityscapes sidewalk), 255 (void) =
// black; class ids beyond the 19 Cityscapes trainIds get a fixed pseudo-random colour.

#include <opencv2/core.hpp>
#include <vector>

namespace flowclas::data {

cv::Vec3b SemanticColor(int label);  // RGB
cv::Vec3b AnomalyColor(int label);   // RGB

cv::Mat ColorizeSemantic(const cv::Mat& labels);  // CV_8UC1 -> CV_8UC3 RGB
cv::Mat ColorizeAnomaly(const cv::Mat& labels);

// Tiles rows of RGB (or gray) images; every tile is resized to `tile_width` wide keeping its
// aspect ratio (nearest-neighbour, so label colours stay exact), with a 4-pixel white gutter.
cv::Mat MakeContactSheet(const std::vector<std::vector<cv::Mat>>& rows, int tile_width);

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_LABEL_COLORS_H_
