#ifndef FLOWCLAS_LOSSES_LOVASZ_SOFTMAX_H_
#define FLOWCLAS_LOSSES_LOVASZ_SOFTMAX_H_

// Lovasz-Softmax (Berman et al. 2018): a convex surrogate of the per-class Jaccard loss.
//
//   probs   B x K x H x W   softmax probabilities (LovaszSoftmax takes logits and applies Softmax)
//   labels  B x H x W       uint8 class ids in [0, K), or ignore_label (those pixels drop out)
// Over the n kept pixels, for each class c present among them (fg_i = 1[y_i = c]):
//   e_i = |fg_i - p_ic|                       errors
//   pi  = the order sorting e descending      e_pi(1) >= e_pi(2) >= ...
//   G   = sum_j fg_j,  I_k = G - sum_{j<=k} fg_pi(j),  U_k = G + sum_{j<=k} (1 - fg_pi(j))
//   J_k = 1 - I_k / U_k,  d_1 = J_1,  d_k = J_k - J_{k-1}     (lovasz_grad)
//   l_c = sum_k e_pi(k) d_k
//   kNumClasses:      L = (1/K) sum_{c present} l_c                        [official]
//   kPresentClasses:  L = (1/|present|) sum_{c present} l_c                (Berman et al.)
//
// Gradient: pi and d depend on the errors only through their order, so away from ties l_c is
// linear in e and  g_p_ic = g w d_rank(i) de_i/dp_ic,  de_i/dp_ic = -1 if y_i = c else +1
// (p lies in (0, 1), so |.| has no kink), w = 1/K or 1/|present|; 0 for ignored pixels and absent
// classes. The forward pass writes these coefficients into one tensor of probs' shape, which is
// all the backward keeps (no permutation is stored). With no kept pixel the loss is 0 [official].
// A label outside [0, K) that is not ignore_label throws std::invalid_argument.
//
// Classes run in parallel (one sort each). Gradients are correct away from ties in e; tests keep
// the probabilities distinct.

#include <cstdint>

#include "graph/scalar.h"
#include "graph/enum_names.h"
#include "graph/tape.h"
#include "losses/labels.h"

namespace flowclas {

enum class LovaszNormalization {
  kNumClasses,      // sum over present classes / K [official]
  kPresentClasses,  // mean over present classes (Berman et al.)
};

template <>
struct EnumNames<LovaszNormalization> {
  static constexpr NamedValue<LovaszNormalization> kTable[] = {
      {LovaszNormalization::kNumClasses, "classes"}, {LovaszNormalization::kPresentClasses, "present"}};
};

struct LovaszOptions {
  LovaszNormalization normalization = LovaszNormalization::kNumClasses;
  uint8_t ignore_label = kVoidLabel;  // pixels with this label do not count
};

template <typename S>
Tensor<S> LovaszSoftmaxFromProbabilities(const Tensor<S>& probs, const Tensor<uint8_t>& labels,
                                         const LovaszOptions& options = {});
template <typename T>
Var<T> LovaszSoftmaxFromProbabilities(const Var<T>& probs, const Tensor<uint8_t>& labels,
                                      const LovaszOptions& options = {});

// Softmax over the K channels of `logits` (B x K x H x W), then the loss above.
template <typename X>
X LovaszSoftmax(const X& logits, const Tensor<uint8_t>& labels, const LovaszOptions& options = {});

}  // namespace flowclas

#endif  // FLOWCLAS_LOSSES_LOVASZ_SOFTMAX_H_
