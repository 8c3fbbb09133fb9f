#include "layers/actnorm.h"

#include "layers/flow_registry.h"

#include <cmath>
#include <string>

#include "graph/ops/channel_affine.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "graph/warning.h"

namespace flowclas {

template <typename T>
Actnorm<T>::Actnorm(int64_t channels) : channels_(channels) {
  b_ = this->AddParameter("b", Tensor<T>(Shape{1, channels, 1, 1}));
  log_s_ = this->AddParameter("log_s", Tensor<T>(Shape{1, channels, 1, 1}));
}

template <typename T>
void Actnorm<T>::InitializeFromData(const Tensor<T>& x) {
  if (x.rank() != 4 || x.dim(1) != channels_)
    ThrowShapeError("Actnorm::InitializeFromData", "expects B x " + std::to_string(channels_) +
                    " x H x W", x.shape());
  const int64_t B = x.dim(0), C = channels_, HW = x.dim(2) * x.dim(3), n = B * HW;
  if (n < 2) ThrowShapeError("Actnorm::InitializeFromData", "needs at least 2 values per channel", x.shape());
  std::vector<double> mean(C, 0.0), stddev(C, 0.0);
  for (int64_t c = 0; c < C; ++c) {
    double s = 0;
    for (int64_t b = 0; b < B; ++b)
      for (int64_t i = 0; i < HW; ++i) s += x[(b * C + c) * HW + i];
    mean[c] = s / n;
    double ss = 0;
    for (int64_t b = 0; b < B; ++b)
      for (int64_t i = 0; i < HW; ++i) {
        const double d = x[(b * C + c) * HW + i] - mean[c];
        ss += d * d;
      }
    stddev[c] = std::sqrt(ss / (n - 1));
  }
  double sum_ok = 0;
  int64_t n_ok = 0;
  for (double s : stddev)
    if (s >= 1e-12) sum_ok += s, ++n_ok;
  const double fallback = n_ok > 0 ? sum_ok / n_ok : 1.0;
  for (int64_t c = 0; c < C; ++c) {
    if (stddev[c] < 1e-12) {
      Warn("Actnorm: channel " + std::to_string(c) +
           " is constant in the initialisation batch; using the mean std of the other channels (" +
           std::to_string(fallback) + ")");
      stddev[c] = fallback;
    }
    b_.mutable_value()[c] = static_cast<T>(mean[c]);
    log_s_.mutable_value()[c] = static_cast<T>(std::log(stddev[c]));
  }
  initialised_ = true;
}

template <typename T>
template <typename X>
FlowResult<X> Actnorm<T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  const X& b = p[0];
  const X& log_s = p[1];
  const X y = ChannelAffine(x, b, log_s, /*inverse=*/false);
  // logdet = -sum_c log_s, the same at every pixel: broadcast onto a zero map.
  const X logdet = Sub(ZeroLogdetMap(x), Sum(log_s, {1}, /*keepdim=*/true));
  return {y, logdet};
}

template <typename T>
template <typename X>
FlowResult<X> Actnorm<T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  const X& b = p[0];
  const X& log_s = p[1];
  const X x = ChannelAffine(y, b, log_s, /*inverse=*/true);
  const X logdet = Add(ZeroLogdetMap(y), Sum(log_s, {1}, /*keepdim=*/true));
  return {x, logdet};
}

template <typename T>
void Actnorm<T>::SaveExtraState(Archive* archive, const std::string& prefix) const {
  archive->PutInts(JoinName(prefix, "initialised"), {initialised_ ? 1 : 0});
}

template <typename T>
void Actnorm<T>::LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) {
  const auto& flag = archive.GetInts(JoinName(prefix, "initialised"));
  if (flag.size() != 1) throw ArchiveError(archive.source() + ": bad Actnorm 'initialised' entry");
  if (commit) initialised_ = flag[0] != 0;
}

FLOWCLAS_INSTANTIATE_FLOW_LAYER(Actnorm)

const FlowLayerType& ActnormType() {
  static const FlowLayerType type = MakeFlowLayerType<NoLayerOptions>(
      {"actnorm", "actnorm", "Glow's per-channel affine normalisation, initialised from data"},
      NoLayerFields, AcceptAll, [](auto tag, const NoLayerOptions&, const FlowLayerBuild& b) {
        return std::make_unique<Actnorm<typename decltype(tag)::type>>(b.channels);
      });
  return type;
}

}  // namespace flowclas
