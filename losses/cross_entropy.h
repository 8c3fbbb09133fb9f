#ifndef FLOWCLAS_LOSSES_CROSS_ENTROPY_H_
#define FLOWCLAS_LOSSES_CROSS_ENTROPY_H_

// Pixel-wise softmax cross-entropy with an ignore label, as
// torch.nn.functional.cross_entropy(logits, labels, ignore_index=255, reduction="mean").
//
//   logits  B x K x H x W   (already at the labels' resolution: the objective upsamples the
//                            segmentation head's logits bilinearly first [official])
//   labels  B x H x W       uint8 class ids in [0, K), or ignore_label (those pixels drop out)
//   V = the n non-ignored pixels,  lse_i = log sum_k exp(x_ik)
//
//   L_ce = (1/n) sum_{i in V} (lse_i - x_{i, y_i})
//   g_x_ik = g (softmax(x_i)_k - 1[k = y_i]) / n   for i in V,   0 for ignored pixels
//
// One fused op: the forward never materialises the log-softmax, and the backward recomputes the
// softmax from the logits it already holds (nothing of logits' size is saved). With no
// non-ignored pixel the loss is 0 with zero gradient (torch would return NaN).
// A label outside [0, K) that is not ignore_label throws std::invalid_argument (map 254 first).

#include <cstdint>

#include "graph/scalar.h"
#include "graph/tape.h"
#include "losses/labels.h"

namespace flowclas {

struct CrossEntropyOptions {
  uint8_t ignore_label = kVoidLabel;  // pixels with this label do not count
};

template <typename S>
Tensor<S> CrossEntropy(const Tensor<S>& logits, const Tensor<uint8_t>& labels,
                       const CrossEntropyOptions& options = {});
template <typename T>
Var<T> CrossEntropy(const Var<T>& logits, const Tensor<uint8_t>& labels,
                    const CrossEntropyOptions& options = {});

}  // namespace flowclas

#endif  // FLOWCLAS_LOSSES_CROSS_ENTROPY_H_
