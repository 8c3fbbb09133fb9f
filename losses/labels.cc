#include "losses/labels.h"

#include "graph/shape.h"

namespace flowclas {

Tensor<uint8_t> DownsampleLabels(const Tensor<uint8_t>& labels, int64_t height, int64_t width,
                                 NearestMode mode) {
  if (labels.rank() != 3) ThrowShapeError("DownsampleLabels", "labels must be B x H x W", labels.shape());
  if (labels.dim(1) == height && labels.dim(2) == width) return labels;
  return ResizeNearest(labels, height, width, mode);
}

}  // namespace flowclas
