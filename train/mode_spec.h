#ifndef FLOWCLAS_TRAIN_MODE_SPEC_H_
#define FLOWCLAS_TRAIN_MODE_SPEC_H_

// The objective modes of the paper's Table 5, and the one table that says what each needs.
//
//   mode             x_out  L_ml  L_con  segmentation (CE + Lovasz on the mix images)   heads
//   baseline          -      yes   -      -                                             -
//   segmentation      -      yes   -      K classes (254 -> ignore)                     seg K
//   binary_seg_oe     yes    yes   -      2 classes: inlier 0, outlier (254) 1          seg 2
//   k_plus_1_seg_oe   yes    yes   -      K+1 classes: outlier (254) = class K          seg K+1
//   outlier_min_oe    yes    yes   -      -, plus -alpha w_om NLL of the mix images'    -
//                                         outlier pixels (unbounded below, as the paper states it)
//   cl_only           yes    yes   yes    -                                             proj
//   full              yes    yes   yes    K classes (254 -> ignore) [official]          proj, seg K
//   k_plus_1_seg_cl   yes    yes   yes    K+1 classes: outlier (254) = class K          proj,
//                                                                                   seg K+1
//
// k_plus_1_seg_cl is not a row of Table 5: it is FlowCLAS with the segmentation of the paper's
// text read as DenseHybrid's and UNO's outlier class, so that the segmentation head puts an
// outlier-vs-inlier gradient on z beside L_con (with --ce_weight=1 --lovasz_weight=1, the
// paper's weights, it is the method section's L_NF with that reading).
//
// "x_out" modes run the model on the stacked [mix; out] batch (so the segmentation head's
// BatchNorm statistics include both, as the official code does) and initialise Actnorm on both;
// the others run on the mix images alone. The projection head exists exactly when L_con is on;
// the segmentation head's size follows from the target.
//
// Everything else reads this table: the trainer (which batch, which init), the model builder
// (which heads), the losses (HybridTerms), flags and configuration files (the names). A new mode
// is one enum value and one row below, plus the code of any new loss term it switches on.

#include <cstdint>

#include "graph/enum_names.h"
#include "losses/hybrid_objective.h"

namespace flowclas::train {

enum class ObjectiveMode {
  kBaseline,      // L_ml only, no outliers
  kSegmentation,  // L_ml + K-class segmentation, no outliers
  kBinarySegOE,   // L_ml + inlier-vs-outlier segmentation (OE)
  kKPlus1SegOE,   // L_ml + (K+1)-class segmentation, outliers = class K (OE)
  kOutlierMinOE,  // L_ml - w_om NLL of the outlier pixels (OE)
  kCLOnly,        // L_ml + L_con (OE)
  kFull,          // L_ml + L_con + K-class segmentation (OE) [official]
  kKPlus1SegCL,   // L_ml + L_con + (K+1)-class segmentation, outliers = class K (OE)
};

struct ModeSpec {
  bool uses_outliers = true;  // x_out joins the batch
  HybridTerms terms;          // the loss terms beside L_ml

  bool projection_head() const { return terms.contrastive; }
  bool segmentation_head() const { return terms.segmentation != SegmentationTarget::kNone; }
  // A projection or a segmentation head: what a heads' warm-up trains.
  bool trains_heads() const { return projection_head() || segmentation_head(); }
  // The segmentation head's classes for a training set of K classes (0: no head).
  int64_t head_classes(int64_t k) const { return SegmentationClasses(terms.segmentation, k); }
};

struct ModeEntry {
  ObjectiveMode value;
  const char* name;
  ModeSpec spec;
};

}  // namespace flowclas::train

namespace flowclas {
template <>
struct EnumNames<train::ObjectiveMode> {
  using ObjectiveMode = train::ObjectiveMode;
  using ModeEntry = train::ModeEntry;
  using Target = SegmentationTarget;
  // The default (official) mode first.
  // clang-format off
  static constexpr ModeEntry kTable[] = {
      {ObjectiveMode::kFull, "full",
       {.uses_outliers = true, .terms = {.contrastive = true, .segmentation = Target::kInlierClasses}}},
      {ObjectiveMode::kBaseline, "baseline",
       {.uses_outliers = false, .terms = {.contrastive = false, .segmentation = Target::kNone}}},
      {ObjectiveMode::kSegmentation, "segmentation",
       {.uses_outliers = false, .terms = {.contrastive = false, .segmentation = Target::kInlierClasses}}},
      {ObjectiveMode::kBinarySegOE, "binary_seg_oe",
       {.uses_outliers = true, .terms = {.contrastive = false, .segmentation = Target::kInlierVsOutlier}}},
      {ObjectiveMode::kKPlus1SegOE, "k_plus_1_seg_oe",
       {.uses_outliers = true, .terms = {.contrastive = false, .segmentation = Target::kOutlierClass}}},
      {ObjectiveMode::kOutlierMinOE, "outlier_min_oe",
       {.uses_outliers = true,
        .terms = {.contrastive = false, .segmentation = Target::kNone, .outlier_min = true}}},
      {ObjectiveMode::kCLOnly, "cl_only",
       {.uses_outliers = true, .terms = {.contrastive = true, .segmentation = Target::kNone}}},
      {ObjectiveMode::kKPlus1SegCL, "k_plus_1_seg_cl",
       {.uses_outliers = true, .terms = {.contrastive = true, .segmentation = Target::kOutlierClass}}},
  };
  // clang-format on
};
}  // namespace flowclas

namespace flowclas::train {

// The row of `mode`.
inline const ModeSpec& SpecOf(ObjectiveMode mode) {
  for (const ModeEntry& entry : EnumNames<ObjectiveMode>::kTable)
    if (entry.value == mode) return entry.spec;
  throw std::logic_error("SpecOf: a mode missing from the mode table");
}

}  // namespace flowclas::train

#endif  // FLOWCLAS_TRAIN_MODE_SPEC_H_
