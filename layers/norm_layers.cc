#include "layers/norm_layers.h"

namespace flowclas {

namespace {
template <typename T>
Tensor<T> Ones(int64_t c) {
  return Tensor<T>(Shape{c}, T(1));
}
}  // namespace

template <typename T>
ChannelLayerNormLayer<T>::ChannelLayerNormLayer(int64_t channels, double eps) : eps_(eps) {
  this->AddParameter("weight", Ones<T>(channels));
  this->AddParameter("bias", Tensor<T>(Shape{channels}));
}

template <typename T>
template <typename X>
X ChannelLayerNormLayer<T>::Apply(const X& x, const ParamList<X>& p) const {
  return ChannelLayerNorm(x, p[0], p[1], eps_);
}

template <typename T>
GroupNormLayer<T>::GroupNormLayer(int64_t channels, int groups, double eps, bool relu)
    : groups_(groups), eps_(eps), relu_(relu) {
  this->AddParameter("weight", Ones<T>(channels));
  this->AddParameter("bias", Tensor<T>(Shape{channels}));
}

template <typename T>
template <typename X>
X GroupNormLayer<T>::Apply(const X& x, const ParamList<X>& p) const {
  return relu_ ? GroupNormRelu(x, p[0], p[1], groups_, eps_)
               : GroupNorm(x, p[0], p[1], groups_, eps_);
}

template <typename T>
BatchNormLayer<T>::BatchNormLayer(int64_t channels, BatchNormOptions options)
    : options_(options), state_(channels) {
  this->AddParameter("weight", Ones<T>(channels));
  this->AddParameter("bias", Tensor<T>(Shape{channels}));
}

template <typename T>
template <typename X>
X BatchNormLayer<T>::Apply(const X& x, const ParamList<X>& p) const {
  using S = typename ScalarOf<X>::type;
  if constexpr (std::is_same_v<S, T>) {
    return BatchNorm(x, p[0], p[1], &state_, options_);
  } else {
    // Jets: the same statistics, but the running averages stay untouched (a copy absorbs them).
    BatchNormState<RealScalar<S>> scratch;
    scratch.running_mean = Cast<RealScalar<S>>(state_.running_mean);
    scratch.running_var = Cast<RealScalar<S>>(state_.running_var);
    BatchNormOptions local = options_;
    local.sync = nullptr;  // a gradient check is one process's
    return BatchNorm(x, p[0], p[1], &scratch, local);
  }
}

template <typename T>
void BatchNormLayer<T>::SaveExtraState(Archive* archive, const std::string& prefix) const {
  archive->PutTensor(JoinName(prefix, "running_mean"), state_.running_mean);
  archive->PutTensor(JoinName(prefix, "running_var"), state_.running_var);
  archive->PutInts(JoinName(prefix, "num_batches_tracked"), {state_.num_batches_tracked});
}

template <typename T>
void BatchNormLayer<T>::LoadExtraState(const Archive& archive, const std::string& prefix,
                                       bool commit) {
  const Shape s = state_.running_mean.shape();
  Tensor<T> mean = archive.GetTensor<T>(JoinName(prefix, "running_mean"), s);
  Tensor<T> var = archive.GetTensor<T>(JoinName(prefix, "running_var"), s);
  const auto& n = archive.GetInts(JoinName(prefix, "num_batches_tracked"));
  if (n.size() != 1) throw ArchiveError(archive.source() + ": bad BatchNorm batch count");
  if (commit) {
    state_.running_mean = std::move(mean);
    state_.running_var = std::move(var);
    state_.num_batches_tracked = n[0];
  }
}

FLOWCLAS_INSTANTIATE_LAYER(ChannelLayerNormLayer)
FLOWCLAS_INSTANTIATE_LAYER(GroupNormLayer)
FLOWCLAS_INSTANTIATE_LAYER(BatchNormLayer)

}  // namespace flowclas
