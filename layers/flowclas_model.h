#ifndef FLOWCLAS_LAYERS_FLOWCLAS_MODEL_H_
#define FLOWCLAS_LAYERS_FLOWCLAS_MODEL_H_

// FlowClasModel: the trainable part of FlowCLAS, on frozen encoder features f (B x C x H x W).
//
//   h      = LayerNorm_c(f)                 learnable, per token [official]; not in the NLL
//            (or h = f with input_norm kNone: see InputNorm)
//   z, ld  = Flow(h)                        L blocks Actnorm -> Permutation -> AffineCoupling
//   log pz = GaussianBase(z)                per pixel (B x 1 x H x W)
//   e      = ProjectionHead(z)              C' = 128, L2-normalised (contrastive term)
//   logits = SegmentationHead(z)            K classes (auxiliary segmentation)
//
// Anomaly score: the formulas of flowclas/score_formula.h (the public header that defines
// ScoreFormula for the library's users and for this code alike), at the resolution asked for.
// Evaluate gives the score and log p_Z from one flow pass, as scoring an image needs both.
//
// Weight decay applies only to the heads' weights and the base's mu and log sigma
// (DecayedParameters); every flow parameter, norm and bias is in UndecayedParameters.

#include <memory>
#include <random>
#include <vector>

#include "flowclas/score_formula.h"
#include "graph/enum_names.h"
#include "layers/flow.h"
#include "layers/gaussian_base.h"
#include "layers/heads.h"

namespace flowclas {

// The formulas' names, for flags and configuration files.
template <>
struct EnumNames<ScoreFormula> {
  static constexpr NamedValue<ScoreFormula> kTable[] = {{ScoreFormula::kOfficial, "official"},
                                                        {ScoreFormula::kPaper, "paper"},
                                                        {ScoreFormula::kDensity, "density"}};
};

// What h is before the flow. The official per-token LayerNorm across channels takes away each
// token's mean and spread over its C channels: nothing for a ViT's features (LayerNorm'd
// already), but for features whose channels are different statistics (the built-in encoder's
// colours, edges and context) those two numbers carry information. kNone leaves f as it is;
// the flow's first Actnorm then standardises each channel.
enum class InputNorm { kLayerNorm, kNone };

template <>
struct EnumNames<InputNorm> {
  static constexpr NamedValue<InputNorm> kTable[] = {{InputNorm::kLayerNorm, "layernorm"},
                                                     {InputNorm::kNone, "none"}};
};

struct FlowClasModelOptions {
  // C (flow.channels, the encoder's feature channels), L, subnet, clamp, seed, and the memory
  // mode (flow.invertible_backward: a way of computing, not part of the architecture, so
  // checkpoints neither record nor need it). flow.seed also draws the heads' initial weights.
  FlowOptions flow;
  int64_t projection_channels = 128;  // C'; 0 = no projection head
  int64_t num_classes = 19;           // K; 0 = no segmentation head
  InputNorm input_norm = InputNorm::kLayerNorm;  // [official]
};

template <typename X>
struct ModelOutput {
  X z;       // B x C x H x W
  X logdet;  // B x 1 x H x W, the flow's per-pixel log-det (the LayerNorm's is not included)
  X log_pz;  // B x 1 x H x W
};

// The anomaly score and the log-likelihood of one flow pass (FlowClasModel::Evaluate).
template <typename T>
struct Evaluation {
  Tensor<T> score;           // B x 1 x height x width, as AnomalyScore
  Tensor<T> log_likelihood;  // B x 1 x H x W, log p_Z per feature cell, as LogLikelihood
};

template <typename T>
class FlowClasModel : public Module<T> {
 public:
  explicit FlowClasModel(const FlowClasModelOptions& options);
  std::string Name() const override { return "FlowClasModel"; }
  const FlowClasModelOptions& options() const { return options_; }

  // Actnorm's data-dependent init from the first training batch (mix + outlier features).
  void InitializeFromData(const Tensor<T>& features);
  bool initialised() const;

  ModelOutput<Var<T>> Forward(const Var<T>& features) const;
  Var<T> Project(const Var<T>& z) const;
  Var<T> Segment(const Var<T>& z) const;
  void set_training(bool training);
  // The segmentation head's BatchNorm synchronised over the processes of a data-parallel run
  // (graph/ops/norm_layers.h); null: this process's batch. `sum` must outlive the model's use.
  void set_batch_norm_sync(const CrossProcessSum* sum);

  // Per-pixel anomaly scores of B x 1 x height x width (no tape). See the formulas above.
  Tensor<T> AnomalyScore(const Tensor<T>& features, int64_t height, int64_t width,
                         ScoreFormula formula = ScoreFormula::kOfficial) const;
  // log p_Z(z) per feature cell, B x 1 x H x W (no tape).
  Tensor<T> LogLikelihood(const Tensor<T>& features) const;
  // Both of the above from one pass of the input norm and the flow (no tape), bit for bit what
  // the two calls give: the flow's kernels are deterministic, so each pass over the same features
  // gives the same z and log-det, and the score and log p_Z are the same functions of them.
  Evaluation<T> Evaluate(const Tensor<T>& features, int64_t height, int64_t width,
                         ScoreFormula formula = ScoreFormula::kOfficial) const;

  std::vector<Var<T>> DecayedParameters() const;
  std::vector<Var<T>> UndecayedParameters() const;
  // The projection and segmentation heads' parameters (empty without heads); every other
  // parameter (LayerNorm if any, flow, base) is the flow's side, the one the anomaly score uses.
  std::vector<Var<T>> HeadParameters() const;

  const Flow<T>& flow() const { return *flow_; }
  const GaussianBase<T>& base() const { return *base_; }
  bool has_projection_head() const { return projection_ != nullptr; }
  bool has_segmentation_head() const { return segmentation_ != nullptr; }

 private:
  // h from f: the input normalisation, or f itself.
  template <typename X>
  X Normalise(const X& features) const {
    return norm_ ? (*norm_)(features) : features;
  }
  // The anomaly score of a flow pass r = Flow(h), at height x width.
  Tensor<T> ScoreOf(const FlowResult<Tensor<T>>& r, int64_t height, int64_t width,
                    ScoreFormula formula) const;

  FlowClasModelOptions options_;
  ChannelLayerNormLayer<T>* norm_ = nullptr;
  Flow<T>* flow_;
  GaussianBase<T>* base_;
  ProjectionHead<T>* projection_ = nullptr;
  SegmentationHead<T>* segmentation_ = nullptr;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_FLOWCLAS_MODEL_H_
