#ifndef FLOWCLAS_DATA_SYNTHETIC_SHAPES_H_
#define FLOWCLAS_DATA_SYNTHETIC_SHAPES_H_

// Shapes and textures for the synthetic data, in two disjoint families:
//
// - the *training outlier* family (Outlier Exposure objects): ellipses, rotated rectangles,
//   convex polygons and triangles, filled with stripes, checkerboards, colour gradients or
//   Gaussian noise;
// - the *test anomaly* family: stars, wobbly blobs, crescents and crosses — concave outlines the
//   training family never has — filled with polka dots, smooth "camouflage" noise, concentric
//   rings or cross-hatching.
//
// A detector that only memorised the training objects does not find the test anomalies, so the
// synthetic test split measures generalisation.
//
//   std::mt19937_64 rng(seed);
//   cv::Mat mask = DrawShape(ShapeFamily::kTestAnomaly, cv::Size(320, 240), center, 60, rng);
//   cv::Mat tex = MakeTexture(ShapeFamily::kTestAnomaly, cv::Size(320, 240), rng);
//   tex.copyTo(image, mask);
//
// Everything is drawn without anti-aliasing, so masks and pixels agree exactly.

#include <opencv2/core.hpp>
#include <random>

namespace flowclas::data {

enum class ShapeFamily { kTrainOutlier, kTestAnomaly };

// A CV_8UC1 0/255 mask of `size` with one shape of the family, about `radius` pixels in size,
// centred near `center`.
cv::Mat DrawShape(ShapeFamily family, cv::Size size, cv::Point center, double radius,
                  std::mt19937_64& rng);

// A CV_8UC3 RGB texture of the family filling `size`.
cv::Mat MakeTexture(ShapeFamily family, cv::Size size, std::mt19937_64& rng);

// Helpers shared with the scene painter.
cv::Scalar RandomColor(std::mt19937_64& rng, int lo = 0, int hi = 255);
// Adds zero-mean Gaussian noise of `sigma` (in 8-bit levels) to an RGB image.
void AddNoise(cv::Mat* image, double sigma, std::mt19937_64& rng);
// Smooth random field in [0, 1] (CV_32F): a coarse random grid upsampled bicubically.
cv::Mat SmoothNoise(cv::Size size, int cells, std::mt19937_64& rng);

}  // namespace flowclas::data

#endif  // FLOWCLAS_DATA_SYNTHETIC_SHAPES_H_
