#ifndef FLOWCLAS_LOSSES_INFO_NCE_H_
#define FLOWCLAS_LOSSES_INFO_NCE_H_

// The contrastive term L_con: supervised InfoNCE over sampled pixel embeddings, with the sampling
// of RPL / the official code (method page, section 4).
//
// Rows. The projection head's output e (L2-normalised, 2B x C' x h x w for the B mix images then
// the B' outlier images x_out) is flattened to one matrix R = NchwToRows(e): row i is pixel
// (b, y, x) in that order, mix rows first (0 .. B h w - 1), then x_out rows.
//
// Sampling (SampleContrastiveSets), on labels downsampled to h x w with the TOP-LEFT pixel of each
// cell ("nearest"):
//   mix outlier = label 254,  mix inlier = label not 254, not 255,
//   x_out object = label 254, x_out background = label not 254, not 255
//   N = min(max_views, |mix outlier|, |mix inlier|, |x_out object|, |x_out background|)
//   when x_out has no background pixel at all (ALLO ignores COCO backgrounds) it is left out of
//   the min and of the contrast set. Each set is a uniformly random N-subset (the first N of a
//   random permutation, drawn from the std::mt19937_64 the caller passes), in the order
//   mix outlier, mix inlier, x_out object, x_out background.
//
// Loss (SupervisedInfoNce), anchors A (M x C', labels a), contrast set Q (Nq x C', labels q) whose
// first M rows are the anchors themselves (so column i is anchor i's "self"):
//   M = 2N:  A = [N mix outliers (1); N mix inliers (0)],  Q = [A; N x_out objects (1); N bg (0)]
//   l_ij = a_i . q_j / tau - max_j' (a_i . q_j' / tau)     (row max detached: a constant)
//   P_ij = 1[a_i = q_j, j != i]  (positives: self excluded),  Neg_ij = 1[a_i != q_j]
//   log_prob_ij = l_ij - log( exp(l_ij) + sum_j' Neg_ij' exp(l_ij') )
//   loss_i = -(1 / sum_j P_ij) sum_j P_ij log_prob_ij,     L_con = (1/M) sum_i loss_i
// Subtracting the row max changes nothing mathematically (log_prob is invariant to a per-row
// shift): it keeps exp from overflowing at tau = 0.13. The loss is composed of taped graph ops
// (MatMul with a transposed operand, Exp, Log, Sum, ...), so its gradient is theirs. With
// W_ij = P_ij / sum_k P_ik, n_i = sum_j Neg_ij exp(l_ij), D_ij = exp(l_ij) + n_i:
//   g_l_ij = -(g/M) [ W_ij (1 - exp(l_ij) / D_ij) - Neg_ij exp(l_ij) sum_k W_ik / D_ik ]
//   g_A = g_S Q / tau,  g_Q = g_S^T A / tau  (S = A Q^T; g_S = g_l), then scattered into R.
// With N = 0 there is nothing to contrast: L_con = 0 (the caller counts such steps).

#include <cstdint>
#include <random>
#include <vector>

#include "graph/tensor.h"
#include "losses/labels.h"

namespace flowclas {

struct InfoNceOptions {
  double tau = 0.13;         // temperature [official Cityscapes; ALLO uses 0.10]
  int64_t max_views = 512;   // cap on N, the size of each sampled set [official]
};

// Row indices into R (mix rows first, x_out rows offset by the mix label map's numel).
struct ContrastiveSets {
  std::vector<int64_t> mix_outlier, mix_inlier;     // the anchors: N each
  std::vector<int64_t> out_object, out_background;  // N each; out_background empty when x_out
                                                    // has no background
  int64_t n() const { return static_cast<int64_t>(mix_outlier.size()); }
  bool uses_background() const { return !out_background.empty(); }
};

// `mix_labels` (B x h x w) and `out_labels` (B' x h' x w') on the feature grid (downsample with
// DownsampleLabels(..., NearestMode::kNearest) first). Draws from *rng only when N > 0.
ContrastiveSets SampleContrastiveSets(const Tensor<uint8_t>& mix_labels,
                                      const Tensor<uint8_t>& out_labels, int64_t max_views,
                                      std::mt19937_64* rng);

// L_con on given anchors and contrast set, as above (labels 0/1; any two values work).
template <typename X>
X SupervisedInfoNce(const X& anchors, const std::vector<uint8_t>& anchor_labels, const X& contrast,
                    const std::vector<uint8_t>& contrast_labels, double tau);

// Gathers A and Q from the rows R (shape (#rows) x C') by `sets` and applies SupervisedInfoNce;
// a scalar 0 without gradient when sets.n() == 0.
template <typename X>
X ContrastiveLoss(const X& rows, const ContrastiveSets& sets, double tau);

}  // namespace flowclas

#endif  // FLOWCLAS_LOSSES_INFO_NCE_H_
