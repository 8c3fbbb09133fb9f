#include "layers/affine_coupling.h"

#include "graph/ops/channels.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/reduce.h"

namespace flowclas {

template <typename Derived, typename T>
template <typename X>
std::pair<X, X> AffineCouplingBase<Derived, T>::ScaleAndShift(const X& x1,
                                                              const ParamList<X>& p) const {
  const X a = static_cast<const Derived&>(*this).Coefficients(x1, p);
  if (a.shape()[1] != 2 * c2_)
    ThrowShapeError("AffineCoupling", "coefficients need 2*C2 = " + std::to_string(2 * c2_) +
                    " channels", a.shape());
  const X s_raw = Slice(a, 1, 0, c2_);
  const X t = Slice(a, 1, c2_, 2 * c2_);
  const X s = options_.clamp_kind == SoftClampKind::kTanh ? SoftClamp(s_raw, options_.clamp)
                                                          : SoftClampScaled(s_raw, options_.clamp);
  return {s, t};
}

template <typename Derived, typename T>
template <typename X>
FlowResult<X> AffineCouplingBase<Derived, T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  if (x.shape().rank() != 4 || x.shape()[1] != c1_ + c2_)
    ThrowShapeError("AffineCoupling", "expects B x " + std::to_string(c1_ + c2_) + " x H x W",
                    x.shape());
  const X x1 = Slice(x, 1, 0, c1_);
  const X x2 = Slice(x, 1, c1_, c1_ + c2_);
  const auto [s, t] = ScaleAndShift(x1, p);
  const X y2 = Add(Mul(x2, Exp(s)), t);
  return {Concat({x1, y2}, 1), Sum(s, {1}, /*keepdim=*/true)};
}

template <typename Derived, typename T>
template <typename X>
FlowResult<X> AffineCouplingBase<Derived, T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  if (y.shape().rank() != 4 || y.shape()[1] != c1_ + c2_)
    ThrowShapeError("AffineCoupling::Inverse", "expects B x " + std::to_string(c1_ + c2_) +
                    " x H x W", y.shape());
  const X y1 = Slice(y, 1, 0, c1_);
  const X y2 = Slice(y, 1, c1_, c1_ + c2_);
  const auto [s, t] = ScaleAndShift(y1, p);
  const X x2 = Mul(Sub(y2, t), Exp(MulScalar(s, -1.0)));
  return {Concat({y1, x2}, 1), MulScalar(Sum(s, {1}, /*keepdim=*/true), -1.0)};
}

template <typename T>
AffineCoupling<T>::AffineCoupling(int64_t channels, const SubnetFactory<T>& subnet, int block,
                                  CouplingOptions options)
    : AffineCouplingBase<AffineCoupling<T>, T>(channels, options) {
  subnet_ = this->AddChild("subnet", subnet(this->c1(), 2 * this->c2(), block));
}

template class AffineCoupling<float>;
template class AffineCoupling<double>;

}  // namespace flowclas
