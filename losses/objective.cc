#include "losses/objective.h"

#include <glog/logging.h>

#include <cmath>
#include <stdexcept>
#include <utility>
#include <vector>

#include "graph/ops/channels.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/layout.h"
#include "graph/ops/resize.h"
#include "graph/shape.h"

namespace flowclas {
namespace {

constexpr std::pair<ObjectiveMode, const char*> kModeNames[] = {
    {ObjectiveMode::kBaseline, "baseline"},         {ObjectiveMode::kSegmentation, "segmentation"},
    {ObjectiveMode::kBinarySegOE, "binary_seg_oe"}, {ObjectiveMode::kKPlus1SegOE, "k_plus_1_seg_oe"},
    {ObjectiveMode::kOutlierMinOE, "outlier_min_oe"}, {ObjectiveMode::kCLOnly, "cl_only"},
    {ObjectiveMode::kFull, "full"}};

bool UsesOutlierImages(ObjectiveMode m) {
  return m != ObjectiveMode::kBaseline && m != ObjectiveMode::kSegmentation;
}
bool UsesContrastive(ObjectiveMode m) {
  return m == ObjectiveMode::kCLOnly || m == ObjectiveMode::kFull;
}
bool UsesSegmentation(ObjectiveMode m) {
  return m == ObjectiveMode::kSegmentation || m == ObjectiveMode::kBinarySegOE ||
         m == ObjectiveMode::kKPlus1SegOE || m == ObjectiveMode::kFull;
}

// The segmentation target of the mix images for the mode, with `k` the head's classes.
Tensor<uint8_t> SegmentationLabels(const Tensor<uint8_t>& labels, ObjectiveMode mode, int64_t k) {
  Tensor<uint8_t> out = labels.Clone();
  if (mode == ObjectiveMode::kBinarySegOE && k != 2)
    throw std::invalid_argument("FlowClasObjective: binary_seg_oe needs a 2-class segmentation "
                                "head, the model has " + std::to_string(k));
  for (int64_t i = 0; i < out.numel(); ++i) {
    uint8_t& y = out[i];
    switch (mode) {
      case ObjectiveMode::kBinarySegOE:
        if (y != kVoidLabel) y = y == kOutlierLabel ? 1 : 0;
        break;
      case ObjectiveMode::kKPlus1SegOE:
        if (y == kOutlierLabel) {
          y = static_cast<uint8_t>(k - 1);
        } else if (y != kVoidLabel && y >= k - 1) {
          throw std::invalid_argument("FlowClasObjective: k_plus_1_seg_oe reserves class " +
                                      std::to_string(k - 1) + " for outliers, but an inlier has "
                                      "label " + std::to_string(y));
        }
        break;
      default:  // K-class segmenter: outlier pixels are ignored [official]
        if (y == kOutlierLabel) y = kVoidLabel;
    }
  }
  return out;
}

void CheckLabels(const Tensor<uint8_t>& labels, int64_t batch, const char* what) {
  if (labels.rank() != 3 || labels.dim(0) != batch)
    throw std::invalid_argument(std::string("FlowClasObjective: ") + what + " must be B x H x W with B = " +
                                std::to_string(batch) + ", got " + labels.shape().ToString());
}

}  // namespace

const char* ObjectiveModeName(ObjectiveMode mode) {
  for (const auto& [m, name] : kModeNames)
    if (m == mode) return name;
  return "unknown";
}

ObjectiveMode ParseObjectiveMode(const std::string& name) {
  std::string valid;
  for (const auto& [m, n] : kModeNames) {
    if (name == n) return m;
    valid += (valid.empty() ? "" : ", ") + std::string(n);
  }
  throw std::invalid_argument("unknown objective mode '" + name + "' (valid: " + valid + ")");
}

template <typename T>
FlowClasObjective<T>::FlowClasObjective(const ObjectiveOptions& options) : options_(options) {}

template <typename T>
ObjectiveResult<T> FlowClasObjective<T>::operator()(const FlowClasModel<T>& model,
                                                    const Var<T>& mix_features,
                                                    const Tensor<uint8_t>& mix_labels,
                                                    const Var<T>& out_features,
                                                    const Tensor<uint8_t>& out_labels,
                                                    std::mt19937_64* rng) {
  const ObjectiveMode mode = options_.mode;
  const Shape& fs = mix_features.shape();
  if (fs.rank() != 4)
    throw std::invalid_argument("FlowClasObjective: mix features must be B x C x h x w, got " +
                                fs.ToString());
  const int64_t batch = fs[0], channels = fs[1], h = fs[2], w = fs[3];
  CheckLabels(mix_labels, batch, "mix labels");
  const bool with_outliers = UsesOutlierImages(mode);
  Var<T> features = mix_features;
  if (with_outliers) {
    if (!out_features.defined() || out_features.numel() == 0)
      throw std::invalid_argument(std::string("FlowClasObjective: mode ") + ObjectiveModeName(mode) +
                                  " needs the outlier images' features");
    const Shape& os = out_features.shape();
    if (os.rank() != 4 || os[1] != channels || os[2] != h || os[3] != w)
      ThrowShapeError("FlowClasObjective", "outlier features must be B' x C x h x w like the mix's",
                      os, fs);
    CheckLabels(out_labels, os[0], "outlier labels");
    features = ConcatBatch({mix_features, out_features});
  }

  const ModelOutput<Var<T>> out = model.Forward(features);
  auto mix_part = [&](const Var<T>& x) { return with_outliers ? SliceBatch(x, 0, batch) : x; };
  const Var<T> log_pz = mix_part(out.log_pz), logdet = mix_part(out.logdet);

  ObjectiveResult<T> r;
  // (name, value, weight) of every term the mode uses, checked before the total is formed.
  struct Term {
    const char* name;
    Var<T> value;
    double weight;
  };
  std::vector<Term> terms;

  const NllResult<Var<T>> ml = MaskedNll(log_pz, logdet, mix_labels, channels, options_.nll);
  r.ml = ScalarValue(ml.loss);
  r.nats_per_dim = ml.nats_per_dim;
  terms.push_back({"L_ml", ml.loss, options_.alpha});

  if (mode == ObjectiveMode::kOutlierMinOE) {
    NllOptions outlier_nll = options_.nll;
    outlier_nll.pixels = NllPixels::kOutliers;
    const NllResult<Var<T>> o = MaskedNll(log_pz, logdet, mix_labels, channels, outlier_nll);
    r.outlier_nll = ScalarValue(o.loss);
    terms.push_back({"L_outlier_nll", o.loss, -options_.alpha * options_.outlier_min_weight});
  }

  if (UsesContrastive(mode)) {
    const Var<T> rows = NchwToRows(model.Project(out.z));
    const ContrastiveSets sets = SampleContrastiveSets(
        DownsampleLabels(mix_labels, h, w, NearestMode::kNearest),
        DownsampleLabels(out_labels, h, w, NearestMode::kNearest), options_.contrastive.max_views,
        rng);
    r.contrastive_n = sets.n();
    r.contrastive_background = sets.uses_background();
    if (sets.n() == 0) {
      r.contrastive_skipped = true;
      ++skipped_contrastive_steps_;
      LOG(WARNING) << "FlowClasObjective: no contrastive pairs this step (N = 0, L_con = 0); "
                   << skipped_contrastive_steps_ << " such steps so far";
    }
    const Var<T> con = ContrastiveLoss(rows, sets, options_.contrastive.tau);
    r.con = ScalarValue(con);
    terms.push_back({"L_con", con, 1.0});
  }

  if (UsesSegmentation(mode)) {
    const int64_t k = model.options().num_classes;
    const Tensor<uint8_t> seg_labels = SegmentationLabels(mix_labels, mode, k);
    Var<T> logits = mix_part(model.Segment(out.z));
    if (logits.shape()[2] != mix_labels.dim(1) || logits.shape()[3] != mix_labels.dim(2))
      logits = ResizeBilinear(logits, mix_labels.dim(1), mix_labels.dim(2));
    const Var<T> ce = CrossEntropy(logits, seg_labels);
    const Var<T> lovasz = LovaszSoftmax(logits, seg_labels, options_.lovasz);
    r.ce = ScalarValue(ce);
    r.lovasz = ScalarValue(lovasz);
    terms.push_back({"L_ce", ce, options_.ce_weight});
    terms.push_back({"L_Lovasz", lovasz, options_.lovasz_weight});
  }

  for (const Term& t : terms) {
    const double v = ScalarValue(t.value);
    if (!std::isfinite(v)) {
      Tape<T>::Current().Clear();  // nothing of this step may reach a Backward
      throw NonFiniteError(std::string(t.name) + " is " + (std::isnan(v) ? "NaN" : "Inf") +
                           " (objective mode " + ObjectiveModeName(mode) + ")");
    }
  }
  Var<T> total = MulScalar(terms[0].value, terms[0].weight);
  for (size_t i = 1; i < terms.size(); ++i)
    total = Add(total, MulScalar(terms[i].value, terms[i].weight));
  r.loss = total;
  r.total = ScalarValue(total);
  return r;
}

template class FlowClasObjective<float>;
template class FlowClasObjective<double>;

}  // namespace flowclas
