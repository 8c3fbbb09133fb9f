#include "layers/spline_coupling.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "graph/ops/channels.h"
#include "layers/flow_registry.h"

namespace flowclas {

template <typename T>
SplineCoupling<T>::SplineCoupling(int64_t channels, const SubnetFactory<T>& subnet, int block,
                                  const RQSplineOptions& spline)
    : c1_(channels - channels / 2), c2_(channels / 2), spline_(spline) {
  if (c2_ < 1) ThrowShapeError("SplineCoupling", "needs C >= 2 channels to split", Shape{channels});
  const std::string why = RQSplineOptionsError(spline);
  if (!why.empty()) throw std::invalid_argument("SplineCoupling: " + why);
  subnet_ =
      this->AddChild("subnet", subnet(c1_, c2_ * RQSplineParamsPerElement(spline.bins), block));
}

template <typename T>
template <typename X>
FlowResult<X> SplineCoupling<T>::Update(const X& in, const ParamList<X>& p, bool inverse,
                                        const char* who) const {
  if (in.shape().rank() != 4 || in.shape()[1] != c1_ + c2_)
    ThrowShapeError(who, "expects B x " + std::to_string(c1_ + c2_) + " x H x W", in.shape());
  const X cond = Slice(in, 1, 0, c1_);
  const X u = subnet_->Forward(cond, this->ChildParams(p, 0));
  auto [out, logdet] = RationalQuadraticSpline(Slice(in, 1, c1_, c1_ + c2_), u, spline_, inverse);
  return {Concat({cond, out}, 1), std::move(logdet)};
}

template <typename T>
template <typename X>
FlowResult<X> SplineCoupling<T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  return Update(x, p, /*inverse=*/false, "SplineCoupling");
}

template <typename T>
template <typename X>
FlowResult<X> SplineCoupling<T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  return Update(y, p, /*inverse=*/true, "SplineCoupling::Inverse");
}

FLOWCLAS_INSTANTIATE_FLOW_LAYER(SplineCoupling)

namespace {

struct SplineCouplingOptions {
  int64_t bins = 8;
  double bound = 3;
  SubnetKind subnet = SubnetKind::kResidual;
  double min_bin_width = 1e-3;
  double min_bin_height = 1e-3;
  double min_derivative = 1e-3;
};

template <typename V>
void SplineCouplingFields(V& v, SplineCouplingOptions& o) {
  v("bins", o.bins, "K, the number of bins");
  v("bound", o.bound, "B: the spline maps [-B, B] onto itself, the identity outside");
  v("subnet", o.subnet, "the subnet giving the spline's 3K-1 values per channel from x1");
  v("min_bin_width", o.min_bin_width, "the least bin width, as a fraction of 2B");
  v("min_bin_height", o.min_bin_height, "the least bin height, as a fraction of 2B");
  v("min_derivative", o.min_derivative, "the least slope at an inner knot");
}

// The spline's options; temperature is sqrt of the subnet's hidden width (SubnetHiddenChannels),
// as nflows divides by sqrt(hidden) (layers/spline_coupling.h).
RQSplineOptions SplineOptionsOf(const SplineCouplingOptions& o, int64_t channels) {
  const int64_t c1 = channels - channels / 2, c2 = channels / 2;
  const int64_t hidden = SubnetHiddenChannels(o.subnet, c1, c2 * RQSplineParamsPerElement(o.bins));
  return {.bins = o.bins,
          .bound = o.bound,
          .min_bin_width = o.min_bin_width,
          .min_bin_height = o.min_bin_height,
          .min_derivative = o.min_derivative,
          .temperature = std::sqrt(static_cast<double>(std::max<int64_t>(hidden, 1)))};
}

}  // namespace

const FlowLayerType& SplineCouplingType() {
  static const FlowLayerType type = MakeFlowLayerType<SplineCouplingOptions>(
      {"spline_coupling", "spline",
       "rational-quadratic spline coupling y2 = RQS(x2; subnet(x1)), linear tails (Neural "
       "Spline Flows, as nflows)"},
      [](auto& v, SplineCouplingOptions& o) { SplineCouplingFields(v, o); },
      [](const SplineCouplingOptions& o, int64_t channels) -> std::string {
        const std::string why = RQSplineOptionsError(SplineOptionsOf(o, channels));
        if (!why.empty()) return why;
        if (channels == 1) return "needs at least 2 channels to split, got 1";
        return "";
      },
      [](auto tag, const SplineCouplingOptions& o, const FlowLayerBuild& b) {
        using T = typename decltype(tag)::type;
        return std::make_unique<SplineCoupling<T>>(b.channels,
                                                   MakeSubnetFactory<T>(o.subnet, b.rng), b.block,
                                                   SplineOptionsOf(o, b.channels));
      });
  return type;
}

}  // namespace flowclas
