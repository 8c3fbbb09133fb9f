#ifndef FLOWCLAS_LAYERS_AFFINE_COUPLING_H_
#define FLOWCLAS_LAYERS_AFFINE_COUPLING_H_

// Affine couplings. The shared base owns the split, the soft clamp, the merge and the log-det;
// a coupling supplies only its coefficients a = (s_raw, t) from the conditioning half.
//
//   x1 = x[:, :C1], x2 = x[:, C1:]      C1 = C - floor(C/2) (= round(C/2)), C2 = floor(C/2)
//   a  = Coefficients(x1)               2 C2 channels: s_raw = a[:, :C2], t = a[:, C2:]
//   s  = clamp tanh(s_raw)              [official, kTanh]   or  clamp tanh(s_raw / clamp)  [kTanhScaled]
//   y  = [x1, x2 exp(s) + t]            logdet per pixel = sum_c s
//   inverse: x2 = (y2 - t) exp(-s), logdet = -sum_c s
//
// The update and its log-det are one fused op with a hand-written backward
// (graph/ops/affine_update.h); only the split of x1 for the coefficients is a separate Slice.
//
// The Jacobian is block triangular (y1 = x1), so log|det J| = sum of s exactly, even when the
// subnet mixes pixels (GroupNorm): s at one pixel depends on x1 only.
//
// AffineCoupling is FrEIA's AffineCouplingOneSided: Coefficients = subnet(x1), the subnet from a
// SubnetFactory (layers/subnets.h).

#include <memory>

#include "graph/ops/affine_update.h"
#include "graph/ops/channels.h"
#include "layers/flow_layer.h"
#include "layers/subnets.h"

namespace flowclas {

// A coupling's options are those of its soft clamp (graph/ops/affine_update.h).
using CouplingOptions = SoftClampOptions;

template <typename Derived, typename T>
class AffineCouplingBase : public FlowLayerBase<Derived, T> {
 public:
  AffineCouplingBase(int64_t channels, CouplingOptions options)
      : c1_(channels - channels / 2), c2_(channels / 2), options_(options) {}

  int64_t c1() const { return c1_; }
  int64_t c2() const { return c2_; }
  const CouplingOptions& coupling_options() const { return options_; }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 private:
  // {y, logdet} of the update by the coefficients of `cond` (x1 forward, y1 inverse).
  template <typename X>
  FlowResult<X> Update(const X& in, const X& cond, const ParamList<X>& p, bool inverse) const;

  int64_t c1_, c2_;
  CouplingOptions options_;
};

// The shared mechanics, defined here so that a coupling in any file can use them.
template <typename Derived, typename T>
template <typename X>
FlowResult<X> AffineCouplingBase<Derived, T>::Update(const X& in, const X& cond,
                                                     const ParamList<X>& p, bool inverse) const {
  const X a = static_cast<const Derived&>(*this).Coefficients(cond, p);
  if (a.shape().rank() != 4 || a.shape()[1] != 2 * c2_)
    ThrowShapeError("AffineCoupling", "coefficients need 2*C2 = " + std::to_string(2 * c2_) +
                    " channels", a.shape());
  auto [y, logdet] = AffineUpdate(
      in, a, AffineUpdateOptions{options_, inverse});
  return {std::move(y), std::move(logdet)};
}

template <typename Derived, typename T>
template <typename X>
FlowResult<X> AffineCouplingBase<Derived, T>::ApplyForward(const X& x, const ParamList<X>& p) const {
  if (x.shape().rank() != 4 || x.shape()[1] != c1_ + c2_)
    ThrowShapeError("AffineCoupling", "expects B x " + std::to_string(c1_ + c2_) + " x H x W",
                    x.shape());
  return Update(x, Slice(x, 1, 0, c1_), p, /*inverse=*/false);
}

template <typename Derived, typename T>
template <typename X>
FlowResult<X> AffineCouplingBase<Derived, T>::ApplyInverse(const X& y, const ParamList<X>& p) const {
  if (y.shape().rank() != 4 || y.shape()[1] != c1_ + c2_)
    ThrowShapeError("AffineCoupling::Inverse", "expects B x " + std::to_string(c1_ + c2_) +
                    " x H x W", y.shape());
  return Update(y, Slice(y, 1, 0, c1_), p, /*inverse=*/true);
}

template <typename T>
class AffineCoupling : public AffineCouplingBase<AffineCoupling<T>, T> {
 public:
  AffineCoupling(int64_t channels, const SubnetFactory<T>& subnet, int block,
                 CouplingOptions options = {});

  std::string Name() const override { return "AffineCoupling"; }

  template <typename X>
  X Coefficients(const X& x1, const ParamList<X>& p) const {
    return subnet_->Forward(x1, this->ChildParams(p, 0));
  }
  const Layer<T>& subnet() const { return *subnet_; }

 private:
  Layer<T>* subnet_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_AFFINE_COUPLING_H_
