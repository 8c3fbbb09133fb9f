#ifndef FLOWCLAS_LOSSES_HYBRID_OBJECTIVE_H_
#define FLOWCLAS_LOSSES_HYBRID_OBJECTIVE_H_

// The FlowCLAS hybrid objective, on the model's outputs (tensors only: no model runs here).
//
//   L = alpha L_ml + L_con + w_ce L_ce + w_lov L_Lovasz      (every term on: the official run)
//       - alpha w_om NLL_out                                (the Outlier-min. ablation only)
//
// Which terms are on is a HybridTerms; the ablation modes of the paper's Table 5 are rows of
// train/mode_spec.h that pick them. L_ml is always on. Inputs, for B mix images (and B' outlier
// images x_out when the contrastive term is on):
//
//   log_pz, logdet  B x 1 x h x w      the mix images' rows of the flow's outputs
//   projections     (B + B') x C' x h x w   the projection head on z of the stacked [mix; out]
//   logits          B x K' x h x w     the segmentation head on the mix images' z
//   mix_labels      B x H x W          image resolution (losses/labels.h); out_labels B' x H x W
//
// Terms (see each loss's header for its math and gradient):
//   L_ml      losses/masked_nll.h      labels downsampled with the centre pixel, official log-det share
//   NLL_out   losses/masked_nll.h      the same on the mix images' pasted (254) pixels
//   L_con     losses/info_nce.h        labels downsampled with the top-left pixel, sets drawn from rng
//   L_ce      losses/cross_entropy.h   logits bilinearly upsampled (align_corners false) to the
//   L_Lovasz  losses/lovasz_softmax.h  label resolution [official], targets per SegmentationTarget
//
// Every term's value is checked before the total is formed: a NaN or Inf throws NonFiniteError
// naming it ("L_con is NaN"). The ops already recorded stay on the thread's tape; the caller that
// owns the tape clears it (train/training_step.h does) so that no Backward runs on them.
//
//   HybridResult<float> r = HybridObjective(inputs, terms, options, &rng);
//   Backward(r.loss);  ... r.con, r.contrastive_n, r.contrastive_skipped

#include <cstdint>
#include <random>
#include <vector>

#include "graph/non_finite_error.h"
#include "graph/ops/norm_layers.h"
#include "losses/cross_entropy.h"
#include "losses/info_nce.h"
#include "losses/lovasz_softmax.h"
#include "losses/masked_nll.h"

namespace flowclas {

// What the segmentation head learns on the mix images, with K the inlier classes.
enum class SegmentationTarget {
  kNone,             // no segmentation term
  kInlierClasses,    // K classes; pasted outlier pixels (254) ignored [official]
  kInlierVsOutlier,  // 2 classes: inlier 0, outlier (254) 1
  kOutlierClass,     // K+1 classes: outlier (254) = class K
};

// The classes a segmentation head needs for `target` with K inlier classes (0 for kNone).
int64_t SegmentationClasses(SegmentationTarget target, int64_t k);

// The mix images' labels as the target's classes: 254 -> ignore (255), -> 1, or -> K' - 1, with
// K' = `classes` (the head's size). Throws std::invalid_argument when the head does not fit the
// target (kInlierVsOutlier needs 2 classes; kOutlierClass an inlier label below K' - 1).
Tensor<uint8_t> SegmentationLabels(const Tensor<uint8_t>& labels, SegmentationTarget target,
                                   int64_t classes);

struct HybridTerms {
  bool contrastive = true;                                         // L_con
  SegmentationTarget segmentation = SegmentationTarget::kInlierClasses;  // L_ce + L_Lovasz
  bool outlier_min = false;                                        // - alpha w_om NLL_out
};

struct HybridObjectiveOptions {
  double alpha = 1e-6;              // weight of L_ml [official and paper]
  double ce_weight = 0.5;           // w_ce [official]; the paper writes 1.0
  double lovasz_weight = 0.5;       // w_lov [official]; the paper writes 1.0
  double outlier_min_weight = 1.0;  // w_om (times alpha, the NLL's scale)
  NllOptions nll;                   // official log-det share, or the exact masked NLL
  InfoNceOptions contrastive;       // tau 0.13, N <= 512
  LovaszOptions lovasz;             // normalised by K [official] or by the present classes
};

template <typename T>
struct HybridInputs {
  Var<T> log_pz, logdet;  // B x 1 x h x w
  int64_t channels = 0;   // C of the features (the NLL's nats/dim)
  Var<T> projections;     // (B + B') x C' x h x w; needed when terms.contrastive
  Var<T> logits;          // B x K' x h x w; needed when terms.segmentation != kNone
  Tensor<uint8_t> mix_labels, out_labels;  // out_labels needed when terms.contrastive
  // Data-parallel training (train/data_parallel.h): the sum over the ranks, each holding a part of
  // the batch, whose gradients are then averaged. L_ce, a mean over the batch's n valid pixels,
  // is then this rank's mean times s = N n_r / n (n_r its valid pixels; n and N summed over the
  // ranks), which makes the ranks' average exactly the whole batch's L_ce, gradient included;
  // `ce` reports the scaled value. Null: one process.
  const CrossProcessSum* ranks = nullptr;
};

// One term that is on, as the total adds it: weight x value.
template <typename T>
struct WeightedTerm {
  const char* name;  // "L_ml", "L_outlier_nll", "L_con", "L_ce", "L_Lovasz"
  Var<T> value;      // the term before its weight, a scalar
  double weight;     // alpha, -alpha w_om, 1, w_ce, w_lov
};

template <typename T>
struct HybridResult {
  Var<T> loss;                   // the total, a scalar: Backward(result.loss)
  // The terms that are on, in the order above; loss = sum of weight x value over them. A term's
  // own gradient (train/diagnostics.h) is a Backward from its value on a retained tape.
  std::vector<WeightedTerm<T>> weighted;
  double total = 0;              // its value
  double ml = 0;                 // L_ml (before alpha)
  double nats_per_dim = 0;       // L_ml per inlier pixel and channel (NaN with no inlier pixel)
  double outlier_nll = 0;        // NLL_out (outlier_min), before weights
  double con = 0;                // L_con
  double ce = 0;                 // L_ce (before w_ce)
  double lovasz = 0;             // L_Lovasz (before w_lov)
  int64_t contrastive_n = 0;     // N, the size of each sampled set
  bool contrastive_skipped = false;     // L_con is on but N = 0, so L_con = 0 this time
  bool contrastive_background = false;  // x_out background pixels were in the contrast set
};

// Throws std::invalid_argument on missing inputs, bad shapes or labels, NonFiniteError on a
// non-finite term. `rng` draws the contrastive sets (unused without L_con).
template <typename T>
HybridResult<T> HybridObjective(const HybridInputs<T>& inputs, const HybridTerms& terms,
                                const HybridObjectiveOptions& options, std::mt19937_64* rng);

}  // namespace flowclas

#endif  // FLOWCLAS_LOSSES_HYBRID_OBJECTIVE_H_
