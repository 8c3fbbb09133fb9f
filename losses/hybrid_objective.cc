#include "losses/hybrid_objective.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "graph/ops/elementwise.h"
#include "graph/ops/layout.h"
#include "graph/ops/resize.h"
#include "graph/shape.h"

namespace flowclas {
namespace {

void CheckLabels(const Tensor<uint8_t>& labels, int64_t batch, const char* what) {
  if (labels.rank() != 3 || labels.dim(0) != batch)
    throw std::invalid_argument(std::string("HybridObjective: ") + what +
                                " must be B x H x W with B = " + std::to_string(batch) + ", got " +
                                labels.shape().ToString());
}

void Require(bool ok, const char* what) {
  if (!ok) throw std::invalid_argument(std::string("HybridObjective: ") + what);
}

}  // namespace

int64_t SegmentationClasses(SegmentationTarget target, int64_t k) {
  switch (target) {
    case SegmentationTarget::kNone: return 0;
    case SegmentationTarget::kInlierClasses: return k;
    case SegmentationTarget::kInlierVsOutlier: return 2;
    case SegmentationTarget::kOutlierClass: return k + 1;
  }
  throw std::logic_error("SegmentationClasses: unknown target");
}

Tensor<uint8_t> SegmentationLabels(const Tensor<uint8_t>& labels, SegmentationTarget target,
                                   int64_t classes) {
  if (target == SegmentationTarget::kInlierVsOutlier && classes != 2)
    throw std::invalid_argument("HybridObjective: the inlier-vs-outlier target needs a 2-class "
                                "segmentation head, the model has " + std::to_string(classes));
  Tensor<uint8_t> out = labels.Clone();
  for (int64_t i = 0; i < out.numel(); ++i) {
    uint8_t& y = out[i];
    switch (target) {
      case SegmentationTarget::kInlierVsOutlier:
        if (y != kVoidLabel) y = y == kOutlierLabel ? 1 : 0;
        break;
      case SegmentationTarget::kOutlierClass:
        if (y == kOutlierLabel) {
          y = static_cast<uint8_t>(classes - 1);
        } else if (y != kVoidLabel && y >= classes - 1) {
          throw std::invalid_argument("HybridObjective: the outlier-class target reserves class " +
                                      std::to_string(classes - 1) + " for outliers, but an inlier "
                                      "has label " + std::to_string(y));
        }
        break;
      default:  // K-class segmenter: outlier pixels are ignored [official]
        if (y == kOutlierLabel) y = kVoidLabel;
    }
  }
  return out;
}

template <typename T>
HybridResult<T> HybridObjective(const HybridInputs<T>& in, const HybridTerms& terms,
                                const HybridObjectiveOptions& options, std::mt19937_64* rng) {
  Require(in.log_pz.defined() && in.logdet.defined(), "log_pz and logdet are required");
  const Shape& ps = in.log_pz.shape();
  Require(ps.rank() == 4, "log_pz must be B x 1 x h x w");
  const int64_t batch = ps[0], h = ps[2], w = ps[3];
  CheckLabels(in.mix_labels, batch, "mix labels");

  HybridResult<T> r;
  // Every term that is on, checked before the total is formed.
  std::vector<WeightedTerm<T>>& on = r.weighted;

  const NllResult<Var<T>> ml = MaskedNll(in.log_pz, in.logdet, in.mix_labels, in.channels, options.nll);
  r.ml = ScalarValue(ml.loss);
  r.nats_per_dim = ml.nats_per_dim;
  on.push_back({"L_ml", ml.loss, options.alpha});

  if (terms.outlier_min) {
    NllOptions outlier_nll = options.nll;
    outlier_nll.pixels = NllPixels::kOutliers;
    const NllResult<Var<T>> o = MaskedNll(in.log_pz, in.logdet, in.mix_labels, in.channels, outlier_nll);
    r.outlier_nll = ScalarValue(o.loss);
    on.push_back({"L_outlier_nll", o.loss, -options.alpha * options.outlier_min_weight});
  }

  if (terms.contrastive) {
    Require(in.projections.defined(), "the contrastive term needs the projections of [mix; out]");
    Require(in.out_labels.numel() > 0, "the contrastive term needs the outlier images' labels");
    const Shape& js = in.projections.shape();
    CheckLabels(in.out_labels, js.rank() == 4 ? js[0] - batch : -1, "outlier labels");
    if (js[2] != h || js[3] != w)
      ThrowShapeError("HybridObjective", "projections must be on log_pz's grid", js, ps);
    const ContrastiveSets sets = SampleContrastiveSets(
        DownsampleLabels(in.mix_labels, h, w, NearestMode::kNearest),
        DownsampleLabels(in.out_labels, h, w, NearestMode::kNearest), options.contrastive.max_views,
        rng);
    r.contrastive_n = sets.n();
    r.contrastive_background = sets.uses_background();
    r.contrastive_skipped = sets.n() == 0;
    const Var<T> con = ContrastiveLoss(NchwToRows(in.projections), sets, options.contrastive.tau);
    r.con = ScalarValue(con);
    on.push_back({"L_con", con, 1.0});
  }

  if (terms.segmentation != SegmentationTarget::kNone) {
    Require(in.logits.defined(), "the segmentation terms need the logits");
    const Shape& ls = in.logits.shape();
    if (ls.rank() != 4 || ls[0] != batch)
      ThrowShapeError("HybridObjective", "logits must be B x K' x h x w", ls, ps);
    const Tensor<uint8_t> seg_labels = SegmentationLabels(in.mix_labels, terms.segmentation, ls[1]);
    Var<T> logits = in.logits;
    if (ls[2] != in.mix_labels.dim(1) || ls[3] != in.mix_labels.dim(2))
      logits = ResizeBilinear(logits, in.mix_labels.dim(1), in.mix_labels.dim(2));
    Var<T> ce = CrossEntropy(logits, seg_labels);
    if (in.ranks) {  // this rank's share of the batch's mean (HybridInputs::ranks)
      const CrossEntropyOptions ce_options;
      double counts[2] = {static_cast<double>(std::count(seg_labels.data(),
                                                         seg_labels.data() + seg_labels.numel(),
                                                         ce_options.ignore_label)),
                          1.0};
      counts[0] = static_cast<double>(seg_labels.numel()) - counts[0];  // the valid pixels
      const double mine = counts[0];
      (*in.ranks)(counts, 2);
      ce = MulScalar(ce, counts[0] > 0 ? counts[1] * mine / counts[0] : 1.0);
    }
    const Var<T> lovasz = LovaszSoftmax(logits, seg_labels, options.lovasz);
    r.ce = ScalarValue(ce);
    r.lovasz = ScalarValue(lovasz);
    on.push_back({"L_ce", ce, options.ce_weight});
    on.push_back({"L_Lovasz", lovasz, options.lovasz_weight});
  }

  for (const WeightedTerm<T>& t : on) {
    const double v = ScalarValue(t.value);
    if (!std::isfinite(v))
      throw NonFiniteError(std::string(t.name) + " is " + (std::isnan(v) ? "NaN" : "Inf"));
  }
  Var<T> total = MulScalar(on[0].value, on[0].weight);
  for (size_t i = 1; i < on.size(); ++i) total = Add(total, MulScalar(on[i].value, on[i].weight));
  r.loss = total;
  r.total = ScalarValue(total);
  return r;
}

template HybridResult<float> HybridObjective(const HybridInputs<float>&, const HybridTerms&,
                                             const HybridObjectiveOptions&, std::mt19937_64*);
template HybridResult<double> HybridObjective(const HybridInputs<double>&, const HybridTerms&,
                                              const HybridObjectiveOptions&, std::mt19937_64*);

}  // namespace flowclas
