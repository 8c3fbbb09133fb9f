#ifndef FLOWCLAS_DATA_COCO_MASK_H_
#define FLOWCLAS_DATA_COCO_MASK_H_

// COCO instance masks: polygons and run-length encodings (RLE) to binary masks.
//
// An RLE stores a binary H x W mask in *column-major* order as alternating run lengths, starting
// with a run of zeros (possibly empty): counts {3, 2, 5} on a 5 x 2 mask = 3 zeros, 2 ones, 5 zeros
// down the first column and on into the second. The counts either come as a JSON array
// ("uncompressed", used by crowd regions in instances_*.json) or as COCO's compressed string:
// each count is written as 5-bit groups in characters offset by 48, with bit 0x20 meaning "more
// groups follow" and bit 0x10 of the last group the sign; from the third count on, the value
// stored is the difference to the count two places earlier.
//
// A polygon is a flat list x0, y0, x1, y1, ... in pixel coordinates where pixel (c, r) covers
// [c, c+1) x [r, r+1); a pixel belongs to the polygon when its centre (c + 0.5, r + 0.5) is inside
// (even-odd rule, half-open edges, so an integer rectangle gets exactly its area). This agrees with
// pycocotools' rasteriser except for pixels the boundary cuts almost in half.
//
//   cv::Mat m = DecodeRle(ParseRleString("52203"), 5, 2);      // CV_8UC1, 1 on the object
//   cv::Mat p = RasterizePolygons({{10, 10, 50, 10, 30, 40}}, 480, 640);
//
// Malformed counts (a sum that is not H*W, negative runs) and polygons with points outside the
// image (beyond a half-pixel tolerance) throw std::runtime_error naming `what`.

#include <cstdint>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace flowclas::data {

// Decodes COCO's compressed RLE string into run lengths.
std::vector<int64_t> ParseRleString(const std::string& s, const std::string& what = "RLE");

// Encodes run lengths in COCO's compressed string form (the inverse of ParseRleString).
std::string EncodeRleString(const std::vector<int64_t>& counts);

// Binary mask (0/1, CV_8UC1, height x width) from column-major run lengths.
cv::Mat DecodeRle(const std::vector<int64_t>& counts, int height, int width,
                  const std::string& what = "RLE");

// Column-major run lengths of a binary mask (nonzero = 1).
std::vector<int64_t> EncodeRle(const cv::Mat& mask);

// Union of the filled polygons as a 0/1 CV_8UC1 mask.
cv::Mat RasterizePolygons(const std::vector<std::vector<double>>& polygons, int height, int width,
                          const std::string& what = "polygon");

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_COCO_MASK_H_
