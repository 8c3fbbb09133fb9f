#ifndef FLOWCLAS_EVAL_MASK_SMOOTHING_H_
#define FLOWCLAS_EVAL_MASK_SMOOTHING_H_

// Mask-based score smoothing [official FlowCLAS post-processing]: inside each class-agnostic
// mask, the anomaly scores that lie outside the mask's most populated histogram bin are replaced
// by the mean score of that bin, which flattens speckle inside objects and road regions.
//
// Masks are applied one after another, in place, in descending predicted-IoU order (a stable
// sort: masks with equal IoU keep their given order); a later mask sees scores already smoothed
// by earlier ones. For one mask M with scores S = {s_p : p in M} (row-major order):
//   edges    e_0..e_N = linspace(min S, max S, N + 1)           (double, numpy's formula)
//   counts   c_k = #{s in [e_k, e_k+1)}, the last bin closed     (numpy.histogram)
//   k        = argmax c_k (first on ties)
//   mean*    = mean of {s in S : e_k <= s < e_k+1}               (half open, even for the last
//                                                                 bin; no change if it is empty)
//   every p in M with s_p < e_k or s_p > e_k+1 gets s_p = mean*
// Pixels outside every mask are untouched. Run it on raw scores, before any sigmoid.
//
// Example (N = 20): a mask over scores {0.10, 0.11, 0.12, 0.50, 0.90} has edges 0.10, 0.14,
// ..., 0.90; bin 0 = [0.10, 0.14) holds three scores, mean* = 0.11, so 0.50 and 0.90 become
// 0.11 and the mask reads {0.10, 0.11, 0.12, 0.11, 0.11}.
//
// Numerics follow the official code (NumPy 1.x + PyTorch, float32 scores) bit for bit: the
// histogram compares the float scores with the double edges, while the mode-bin selection and the
// replacement compare with the edges rounded to float (NumPy 1.x / PyTorch scalar casting), and
// mean* is NumPy's float32 pairwise sum divided by the count in double, rounded to float.

#include <string>
#include <vector>

#include <opencv2/core.hpp>

namespace flowclas::eval {

// One class-agnostic mask: CV_8UC1, nonzero inside, the size of the score map.
struct ScoreMask {
  cv::Mat mask;
  double predicted_iou = 1.0;  // order key (higher first); 1.0 when the source gives none
  std::string source;          // file (and id) it came from, for error messages
};

struct MaskSmoothingOptions {
  int num_bins = 20;        // histogram bins per mask (N)
  bool sort_by_iou = true;  // false: apply the masks in the given order
};

// Smooths `scores` (CV_32FC1) in place. Throws std::invalid_argument naming the mask's source
// when a mask is not CV_8UC1 or not the size of the score map.
void SmoothScoresWithMasks(const std::vector<ScoreMask>& masks, cv::Mat* scores,
                           const MaskSmoothingOptions& options = {});

// The same on a region map (CV_32SC1, the score map's size): each id >= 0 is one mask, ids < 0
// belong to no mask. Regions are disjoint, so they are applied in increasing id order without
// sorting, and one pass over the pixels buckets them (no full-size mask per region).
void SmoothScoresWithRegions(const cv::Mat& regions, cv::Mat* scores,
                             const MaskSmoothingOptions& options = {});

// NumPy's float32 pairwise summation (numpy/core/src/umath/loops_utils.h.src), exposed for tests.
float NumpyPairwiseSum(const float* x, int64_t n);

}  // namespace flowclas::eval

#endif  // FLOWCLAS_EVAL_MASK_SMOOTHING_H_
