#ifndef FLOWCLAS_LOSSES_LABELS_H_
#define FLOWCLAS_LOSSES_LABELS_H_

// Label maps as the losses read them, and the plumbing every loss shares.
//
// A label map is a Tensor<uint8_t> of B x H x W at image resolution:
//   0 .. K-1   inlier class ids (Cityscapes trainIds)
//   254        a pasted outlier pixel (kOutlierLabel) in a mix image; the object in x_out
//   255        void / padding (kVoidLabel), ignored by every loss
// x_out's map holds 254 (object), 0 (background) and 255 (padding).
//
// The feature grid is coarser than the image (ViT: 14 x 14 pixels per token), so the NLL and the
// contrastive term downsample the labels with torch's nearest modes (graph/ops/resize.h):
//   NLL       NearestMode::kNearestExact  the centre pixel of each cell [official]
//   InfoNCE   NearestMode::kNearest       the top-left pixel of each cell [official]
//
// Losses are written once over the kinds of value of graph/value_kinds.h (Var<T> taped, Tensor<S>
// for float, double and the jets the gradient checks push through), like the layers; they are
// instantiated with FLOWCLAS_FOR_EACH_VALUE.

#include <cstdint>
#include <vector>

#include "graph/ops/resize.h"
#include "graph/scalar.h"
#include "graph/tensor.h"
#include "graph/value_kinds.h"

namespace flowclas {

constexpr uint8_t kOutlierLabel = 254;
constexpr uint8_t kVoidLabel = 255;

inline bool IsInlierLabel(uint8_t y) { return y != kOutlierLabel && y != kVoidLabel; }

// B x H x W -> B x height x width with the given nearest mode; a map already at that size is
// returned as it is. Throws std::invalid_argument unless `labels` is rank 3.
Tensor<uint8_t> DownsampleLabels(const Tensor<uint8_t>& labels, int64_t height, int64_t width,
                                 NearestMode mode);

// The real part of a one-element X (a scalar loss) as a double, for reporting.
template <typename X>
double ScalarValue(const X& x) {
  return static_cast<double>(RealPart(ValueOf(x)[0]));
}

// A scalar X holding 0 that carries no gradient (a loss term with nothing to average).
template <typename X>
X ZeroScalar() {
  return Constant<X>(Tensor<double>(Shape{}));
}

}  // namespace flowclas

#endif  // FLOWCLAS_LOSSES_LABELS_H_
