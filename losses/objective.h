#ifndef FLOWCLAS_LOSSES_OBJECTIVE_H_
#define FLOWCLAS_LOSSES_OBJECTIVE_H_

// The FlowCLAS training objective and the ablation modes of the paper's Table 5.
//
//   L = alpha L_ml + L_con + w_ce L_ce + w_lov L_Lovasz              (kFull, the default)
//
// One call runs the model once on the mix features and the outlier (x_out) features stacked into
// one batch [mix; out] — as the official code does, so the segmentation head's BatchNorm
// statistics include both — and computes each term the mode asks for:
//
//   mode           x_out  L_ml  L_con  segmentation (CE + Lovasz on the mix images)
//   kBaseline       -      yes   -      -
//   kSegmentation   -      yes   -      K classes (254 -> ignore)
//   kBinarySegOE    yes    yes   -      2 classes: inlier 0, outlier (254) 1
//   kKPlus1SegOE    yes    yes   -      K+1 classes: outlier (254) = class K
//   kOutlierMinOE   yes    yes   -      -      plus -alpha w_om NLL_out (minimise the log-likelihood
//                                              of the mix images' outlier pixels; unbounded below,
//                                              as the paper states it)
//   kCLOnly         yes    yes   yes    -
//   kFull           yes    yes   yes    K classes (254 -> ignore) [official]
//
// Modes without x_out ("no outliers") run the model on the mix features alone and ignore any
// outlier inputs. K is the model's segmentation head size (for kKPlus1SegOE the head has K+1
// outputs, the last one the outlier class; for kBinarySegOE it must have 2).
//
// Terms (see each loss's header for its math and gradient):
//   L_ml    losses/masked_nll.h    labels downsampled with the centre pixel, official log-det share
//   L_con   losses/info_nce.h      projections of z, labels downsampled with the top-left pixel,
//                                  sets drawn from the rng passed in
//   L_ce    losses/cross_entropy.h   logits of the mix images bilinearly upsampled (align_corners
//   L_lov   losses/lovasz_softmax.h  false) to the label resolution [official]
//
// Every term's value is checked before the total is formed: a NaN or Inf throws NonFiniteError
// naming it ("L_con is NaN"), after clearing this thread's tape, so no Backward runs on it.
//
//   FlowClasObjective<float> objective({});                   // kFull, official defaults
//   ObjectiveResult<float> r = objective(model, mix, mix_labels, out, out_labels, &rng);
//   Backward(r.loss);  ... r.con, r.contrastive_n, objective.skipped_contrastive_steps()

#include <cstdint>
#include <random>
#include <string>

#include "graph/non_finite_error.h"
#include "layers/flowclas_model.h"
#include "losses/cross_entropy.h"
#include "losses/info_nce.h"
#include "losses/lovasz_softmax.h"
#include "losses/masked_nll.h"

namespace flowclas {

enum class ObjectiveMode {
  kBaseline,       // L_ml only, no outliers
  kSegmentation,   // L_ml + K-class segmentation, no outliers
  kBinarySegOE,    // L_ml + inlier-vs-outlier segmentation (OE)
  kKPlus1SegOE,    // L_ml + (K+1)-class segmentation, outliers = class K (OE)
  kOutlierMinOE,   // L_ml - w_om NLL of the outlier pixels (OE)
  kCLOnly,         // L_ml + L_con (OE)
  kFull,           // L_ml + L_con + K-class segmentation (OE) [official]
};

const char* ObjectiveModeName(ObjectiveMode mode);
// "baseline", "segmentation", "binary_seg_oe", "k_plus_1_seg_oe", "outlier_min_oe", "cl_only",
// "full"; throws std::invalid_argument naming the valid values otherwise.
ObjectiveMode ParseObjectiveMode(const std::string& name);

struct ObjectiveOptions {
  ObjectiveMode mode = ObjectiveMode::kFull;
  double alpha = 1e-6;          // weight of L_ml [official and paper]
  double ce_weight = 0.5;       // w_ce [official]; the paper writes 1.0
  double lovasz_weight = 0.5;   // w_lov [official]; the paper writes 1.0
  double outlier_min_weight = 1.0;  // w_om, kOutlierMinOE only (times alpha, the NLL's scale)
  NllOptions nll;               // official log-det share, or the exact masked NLL
  InfoNceOptions contrastive;   // tau 0.13, N <= 512
  LovaszOptions lovasz;         // normalised by K [official] or by the present classes
};

template <typename T>
struct ObjectiveResult {
  Var<T> loss;                   // the total, a scalar: Backward(result.loss)
  double total = 0;              // its value
  double ml = 0;                 // L_ml (before alpha)
  double nats_per_dim = 0;       // L_ml per inlier pixel and channel (NaN with no inlier pixel)
  double outlier_nll = 0;        // NLL of the mix outlier pixels (kOutlierMinOE), before weights
  double con = 0;                // L_con
  double ce = 0;                 // L_ce (before w_ce)
  double lovasz = 0;             // L_Lovasz (before w_lov)
  int64_t contrastive_n = 0;     // N, the size of each sampled set
  bool contrastive_skipped = false;     // the mode uses L_con but N = 0, so L_con = 0
  bool contrastive_background = false;  // x_out background pixels were in the contrast set
};

template <typename T>
class FlowClasObjective {
 public:
  explicit FlowClasObjective(const ObjectiveOptions& options);
  const ObjectiveOptions& options() const { return options_; }

  // mix_features B x C x h x w and out_features B' x C x h x w (constants: the frozen encoder's);
  // mix_labels B x H x W and out_labels B' x H' x W' at image resolution (losses/labels.h).
  // Outlier inputs may be left undefined / empty for kBaseline and kSegmentation. `rng` draws the
  // contrastive sets. Throws std::invalid_argument on bad shapes or labels, NonFiniteError on a
  // non-finite term.
  ObjectiveResult<T> operator()(const FlowClasModel<T>& model, const Var<T>& mix_features,
                                const Tensor<uint8_t>& mix_labels, const Var<T>& out_features,
                                const Tensor<uint8_t>& out_labels, std::mt19937_64* rng);

  // Steps whose mode uses L_con but had N = 0 (logged as a warning each time).
  int64_t skipped_contrastive_steps() const { return skipped_contrastive_steps_; }

 private:
  ObjectiveOptions options_;
  int64_t skipped_contrastive_steps_ = 0;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LOSSES_OBJECTIVE_H_
