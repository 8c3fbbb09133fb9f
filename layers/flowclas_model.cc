#include "layers/flowclas_model.h"

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/resize.h"
#include "layers/actnorm.h"

namespace flowclas {

template <typename T>
FlowClasModel<T>::FlowClasModel(const FlowClasModelOptions& options) : options_(options) {
  const int64_t c = options.flow.channels;
  if (options.input_norm == InputNorm::kLayerNorm)
    norm_ = this->AddChild("norm", std::make_unique<ChannelLayerNormLayer<T>>(c));
  flow_ = this->AddChild("flow", std::make_unique<Flow<T>>(options.flow));
  base_ = this->AddChild("base", std::make_unique<GaussianBase<T>>(c));
  // The heads: a stream apart from the flow's.
  std::mt19937_64 rng(options.flow.seed ^ 0x9E3779B97F4A7C15ull);
  if (options.projection_channels > 0)
    projection_ = this->AddChild(
        "proj", std::make_unique<ProjectionHead<T>>(c, options.projection_channels, &rng));
  if (options.num_classes > 0)
    segmentation_ = this->AddChild(
        "seg", std::make_unique<SegmentationHead<T>>(c, options.num_classes, &rng));
}

template <typename T>
void FlowClasModel<T>::InitializeFromData(const Tensor<T>& features) {
  NoGradScope no_grad;
  flow_->InitializeFromData(Normalise(features));
}

template <typename T>
bool FlowClasModel<T>::initialised() const {
  for (size_t i = 0; i < flow_->num_layers(); ++i)
    if (const auto* a = dynamic_cast<const Actnorm<T>*>(&flow_->layer(i)); a && !a->initialised())
      return false;
  return true;
}

template <typename T>
ModelOutput<Var<T>> FlowClasModel<T>::Forward(const Var<T>& features) const {
  if (features.shape().rank() != 4 || features.shape()[1] != options_.flow.channels)
    ThrowShapeError("FlowClasModel", "expects encoder features B x " +
                                         std::to_string(options_.flow.channels) + " x H x W",
                    features.shape());
  const FlowResult<Var<T>> r = flow_->Forward(Normalise(features));
  return {r.y, r.logdet, (*base_)(r.y)};
}

template <typename T>
Var<T> FlowClasModel<T>::Project(const Var<T>& z) const {
  if (!projection_) throw std::logic_error("FlowClasModel: built without a projection head");
  return (*projection_)(z);
}

template <typename T>
Var<T> FlowClasModel<T>::Segment(const Var<T>& z) const {
  if (!segmentation_) throw std::logic_error("FlowClasModel: built without a segmentation head");
  return (*segmentation_)(z);
}

template <typename T>
void FlowClasModel<T>::set_training(bool training) {
  if (segmentation_) segmentation_->set_training(training);
}

template <typename T>
void FlowClasModel<T>::set_batch_norm_sync(const CrossProcessSum* sum) {
  if (segmentation_) segmentation_->set_sync(sum);
}

template <typename T>
Tensor<T> FlowClasModel<T>::ScoreOf(const FlowResult<Tensor<T>>& r, int64_t height, int64_t width,
                                    ScoreFormula formula) const {
  if (formula == ScoreFormula::kOfficial) {
    const Tensor<T> p = Exp(base_->MeanLogDensity(r.y, /*with_constant=*/false));
    return AddScalar(MulScalar(ResizeBilinear(p, height, width), -1.0), 1.0);
  }
  Tensor<T> m = base_->MeanLogDensity(r.y, /*with_constant=*/true);
  if (formula == ScoreFormula::kDensity)
    m = Add(m, MulScalar(r.logdet, 1.0 / static_cast<double>(r.y.dim(1))));
  return AddScalar(MulScalar(Exp(ResizeBilinear(m, height, width)), -1.0), 1.0);
}

template <typename T>
Tensor<T> FlowClasModel<T>::AnomalyScore(const Tensor<T>& features, int64_t height, int64_t width,
                                         ScoreFormula formula) const {
  NoGradScope no_grad;
  return ScoreOf(flow_->Forward(Normalise(features)), height, width, formula);
}

template <typename T>
Tensor<T> FlowClasModel<T>::LogLikelihood(const Tensor<T>& features) const {
  NoGradScope no_grad;
  return (*base_)(flow_->Forward(Normalise(features)).y);
}

template <typename T>
Evaluation<T> FlowClasModel<T>::Evaluate(const Tensor<T>& features, int64_t height, int64_t width,
                                         ScoreFormula formula) const {
  NoGradScope no_grad;
  const FlowResult<Tensor<T>> r = flow_->Forward(Normalise(features));
  return {ScoreOf(r, height, width, formula), (*base_)(r.y)};
}

template <typename T>
std::vector<Var<T>> FlowClasModel<T>::DecayedParameters() const {
  std::vector<Var<T>> out = base_->Parameters();  // mu, log sigma
  auto add_weights = [&out](const Module<T>* head) {
    if (!head) return;
    const std::vector<Var<T>> params = head->Parameters();
    const std::vector<std::string> names = head->ParameterNames();
    for (size_t i = 0; i < params.size(); ++i)
      // conv weights only: not biases, not the BatchNorm's affine parameters
      if (names[i].find("conv") == 0 && names[i].size() > 7 &&
          names[i].compare(names[i].size() - 7, 7, ".weight") == 0)
        out.push_back(params[i]);
  };
  add_weights(projection_);
  add_weights(segmentation_);
  return out;
}

template <typename T>
std::vector<Var<T>> FlowClasModel<T>::UndecayedParameters() const {
  const std::vector<Var<T>> decayed = DecayedParameters();
  std::vector<Var<T>> out;
  for (const Var<T>& p : this->Parameters())
    if (!Contains(decayed, p)) out.push_back(p);
  return out;
}

template <typename T>
std::vector<Var<T>> FlowClasModel<T>::HeadParameters() const {
  std::vector<Var<T>> out;
  for (const Module<T>* head :
       {static_cast<const Module<T>*>(projection_), static_cast<const Module<T>*>(segmentation_)})
    if (head)
      for (const Var<T>& p : head->Parameters()) out.push_back(p);
  return out;
}

template class FlowClasModel<float>;
template class FlowClasModel<double>;

}  // namespace flowclas
