#include "layers/flow.h"

#include <set>

#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "layers/flow_registry.h"
#include "layers/named_flows.h"

namespace flowclas {

template <typename T>
Flow<T>::Flow(const FlowOptions& options) : invertible_backward_(options.invertible_backward) {
  const NamedFlowDefaults defaults{options.blocks, options.subnet, options.coupling};
  const FlowSpec spec =
      options.spec.empty() ? OfficialFlowSpec(defaults) : ResolveFlowSpec(options.spec, defaults);
  spec_text_ = FlowSpecText(spec);
  // One generator for every layer's initial weights, drawn in flow order.
  std::mt19937_64 rng(options.seed);
  std::set<std::string> names;
  for (const FlowLayerPlace& place : FlattenFlowSpec(spec)) {
    const FlowLayerType& type = *FindFlowLayerType(place.spec->type);
    const std::string why = type.check_channels(place.spec->options, options.channels);
    if (!why.empty())
      throw FlowSpecError(FlowSpecErrorPrefix(options.spec.empty() ? spec_text_ : options.spec,
                                              place.spec->column) +
                          type.names.name + ": " + why);
    // "<block>.<child>", "<block>.<child>2" for a second layer of the type in one block.
    std::string name = std::to_string(place.block) + "." + type.names.child_name;
    for (int k = 2; names.count(name); ++k)
      name = std::to_string(place.block) + "." + type.names.child_name + std::to_string(k);
    names.insert(name);
    layers_.push_back(this->AddChild(
        name,
        type.Build<T>(place.spec->options, {options.channels, place.block, options.seed, &rng})));
    types_.push_back(type.names.name);
  }
}

template <typename T>
Flow<T>::Flow(std::vector<std::unique_ptr<FlowLayer<T>>> layers) {
  for (size_t i = 0; i < layers.size(); ++i) {
    layers_.push_back(this->AddChild(std::to_string(i), std::move(layers[i])));
    types_.emplace_back();
  }
}

template <typename T>
void Flow<T>::InitializeFromData(const Tensor<T>& x) {
  NoGradScope no_grad;
  Tensor<T> h = x;
  for (size_t i = 0; i < layers_.size(); ++i) {
    layers_[i]->InitializeFromData(h);
    if (i + 1 < layers_.size()) h = layers_[i]->Forward(h).y;
  }
}

template <typename T>
template <typename X>
FlowResult<X> Flow<T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  if constexpr (std::is_same_v<X, Var<T>>) {
    bool needs_grad = NeedsGrad(x);
    for (size_t i = 0; i < p.size(); ++i) needs_grad = needs_grad || NeedsGrad(p[i]);
    if (invertible_backward_ && needs_grad && !layers_.empty())
      return ForwardWithInvertibleBackward(x, p);
  }
  FlowResult<X> r{x, X()};
  for (size_t i = 0; i < layers_.size(); ++i) {
    FlowResult<X> step = layers_[i]->Forward(r.y, this->ChildParams(p, i));
    r.y = step.y;
    r.logdet = i == 0 ? step.logdet : Add(r.logdet, step.logdet);
  }
  return r;
}

template <typename T>
template <typename X>
FlowResult<X> Flow<T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  FlowResult<X> r{y, X()};
  for (size_t k = layers_.size(); k-- > 0;) {
    FlowResult<X> step = layers_[k]->Inverse(r.y, this->ChildParams(p, k));
    r.y = step.y;
    r.logdet = k + 1 == layers_.size() ? step.logdet : Add(r.logdet, step.logdet);
  }
  return r;
}

template <typename T>
FlowResult<Var<T>> Flow<T>::ForwardWithInvertibleBackward(const Var<T>& x,
                                                          const ParamList<Var<T>>& p) const {
  // The forward pass on bare tensors: nothing is taped, nothing but z and the log-det is kept.
  std::vector<Var<T>> params(p.size());
  for (size_t i = 0; i < p.size(); ++i) params[i] = p[i];
  std::vector<Tensor<T>> values = ParamsAs<Tensor<T>>(params);
  const FlowResult<Tensor<T>> out = this->ApplyForward(x.value(), ParamList<Tensor<T>>(values));

  // z and the log-det are recorded as a pair, so that one backward closure receives both
  // gradients (an output that received none contributes zeros).
  Var<T> z(out.y), logdet(out.logdet);
  RecordPair<T>(z, logdet,
                [this, x, params = std::move(params), values = std::move(values), z_value = out.y,
                 logdet_shape = out.logdet.shape()](const Tensor<T>& g_z, const Tensor<T>& g_ld) {
                  const ParamList<Var<T>> p(params);
                  const ParamList<Tensor<T>> pv(values);
                  // the same for every layer
                  const Tensor<T> g_logdet = g_ld.defined() ? g_ld : Tensor<T>(logdet_shape);
                  Tensor<T> g_y = g_z.defined() ? g_z : Tensor<T>(z_value.shape());
                  Tensor<T> y = z_value;
                  for (size_t i = layers_.size(); i-- > 0;) {
                    const Tensor<T> layer_x = layers_[i]->Inverse(y, this->ChildParams(pv, i)).y;
                    g_y = LayerBackward(i, layer_x, p, g_y, g_logdet);
                    y = layer_x;
                  }
                  if (x.requires_grad()) x.AccumulateGrad(g_y);
                });
  return {z, logdet};
}

template <typename T>
Tensor<T> Flow<T>::LayerBackward(size_t i, const Tensor<T>& x, const ParamList<Var<T>>& p,
                                 const Tensor<T>& g_y, const Tensor<T>& g_logdet) const {
  TapeScope<T> scope;
  const Var<T> input(x, /*requires_grad=*/true);
  const FlowResult<Var<T>> r = layers_[i]->Forward(input, this->ChildParams(p, i));
  // <y, g_y> + <logdet, g_logdet>: its gradient at y is g_y * 1 and at logdet g_logdet * 1,
  // exactly the seeds, so one scalar root carries both.
  Var<T> root = Sum(Mul(r.y, Var<T>(g_y)));
  if (r.logdet.requires_grad()) root = Add(root, Sum(Mul(r.logdet, Var<T>(g_logdet))));
  Backward(root);
  return input.has_grad() ? input.grad() : Tensor<T>(x.shape());
}

FLOWCLAS_INSTANTIATE_FLOW_LAYER(Flow)

}  // namespace flowclas
