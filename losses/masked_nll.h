#ifndef FLOWCLAS_LOSSES_MASKED_NLL_H_
#define FLOWCLAS_LOSSES_MASKED_NLL_H_

// The maximum-likelihood term L_ml of FlowCLAS (method page, section 3).
//
// Inputs, on the feature grid of the B mix images (slice them off the mix + outlier batch):
//   log_pz  B x 1 x h x w   log p_Z(z) per pixel, summed over the C channels (GaussianBase)
//   logdet  B x 1 x h x w   the flow's per-pixel log-det (Actnorm + every coupling's sum of s)
//   labels  B x H x W       uint8 label map at image resolution (losses/labels.h); downsampled
//                           to h x w with the centre pixel of each cell ("nearest-exact")
// M_b(p) = 1 for a selected pixel (default: inlier, label not 254 and not 255), n_b = sum_p M_b(p),
// n_pix = h w, ld_b = sum_p logdet_b(p):
//
//   kOfficial:     NLL_b = -[ sum_p M_b(p) log_pz_b(p) + (n_b / n_pix) ld_b ]
//   kExactMasked:  NLL_b = -sum_p M_b(p) (log_pz_b(p) + logdet_b(p))
//   L_ml = (1/B) sum_b NLL_b
//
// kOfficial spreads the image's whole log-det over its inlier pixels in proportion to their number
// (what the official code optimises); kExactMasked is the masked NLL a per-pixel density defines.
// Gradients:
//   g_log_pz_b(p) = -g M_b(p) / B
//   g_logdet_b(p) = -g (n_b / n_pix) / B       (kOfficial)
//                 = -g M_b(p) / B              (kExactMasked)
//
// nats/dim = sum_b NLL_b / (C sum_b n_b), the NLL per selected pixel and channel (NaN without a
// selected pixel). A continuous density can exceed 1, so a negative value is normal.
// With no selected pixel L_ml is exactly 0 (not NaN), as in the official code.

#include <cstdint>

#include "graph/enum_names.h"
#include "graph/tensor.h"
#include "losses/labels.h"

namespace flowclas {

enum class NllLogDet {
  kOfficial,     // (n_selected / n_pix) x the image's total log-det [official]
  kExactMasked,  // the per-pixel log-det summed over the selected pixels (option)
};

enum class NllPixels {
  kInliers,   // label not 254 and not 255: L_ml
  kOutliers,  // label 254: the outliers' NLL, which the Outlier-min. ablation maximises
};

template <>
struct EnumNames<NllLogDet> {
  static constexpr NamedValue<NllLogDet> kTable[] = {{NllLogDet::kOfficial, "official"},
                                                     {NllLogDet::kExactMasked, "exact"}};
};

struct NllOptions {
  NllLogDet logdet = NllLogDet::kOfficial;
  NllPixels pixels = NllPixels::kInliers;
};

template <typename X>
struct NllResult {
  X loss;                         // L_ml, a scalar (shape [])
  double nats_per_dim = 0;        // sum_b NLL_b / (C * selected_pixels); NaN when none
  int64_t selected_pixels = 0;    // sum_b n_b on the feature grid
};

// `channels` is C (for nats/dim only). Throws std::invalid_argument on inconsistent shapes.
template <typename X>
NllResult<X> MaskedNll(const X& log_pz, const X& logdet, const Tensor<uint8_t>& labels,
                       int64_t channels, const NllOptions& options = {});

}  // namespace flowclas

#endif  // FLOWCLAS_LOSSES_MASKED_NLL_H_
