#ifndef FLOWCLAS_LAYERS_SPLINE_COUPLING_H_
#define FLOWCLAS_LAYERS_SPLINE_COUPLING_H_

// The rational-quadratic spline coupling of Neural Spline Flows (Durkan et al. 2019), as nflows'
// PiecewiseRationalQuadraticCouplingTransform with tails="linear" computes it
// (nflows/transforms/coupling.py), split and subnet as our affine coupling's:
//
//   x1 = x[:, :C1], x2 = x[:, C1:]       C1 = C - floor(C/2), C2 = floor(C/2)
//   u  = subnet(x1)                      C2 (3K - 1) channels: transformed channel c's 3K - 1
//                                        values at c (3K-1) .. c (3K-1) + 3K-2, in the order K
//                                        width logits, K height logits, K - 1 inner derivatives
//                                        (nflows' reshape of B x C2 (3K-1) x H x W to
//                                        B x C2 x H x W x 3K-1)
//   y  = [x1, RQS(x2; u)]                logdet per pixel = sum_c log dy2_c / dx2_c
//   inverse: x2 = RQS^-1(y2; subnet(y1))
//
// RQS is the elementwise spline of graph/ops/rq_spline.h: K bins on [-B, B], identity outside
// (log-det 0), end derivatives 1. The Jacobian is block triangular (y1 = x1), so the log-det is
// exact even when the subnet mixes pixels.
//
// The softmax temperature: nflows divides the width and height logits by sqrt(hidden) when its
// subnet has a hidden_features or hidden_channels attribute (coupling.py, _piecewise_cdf), so
// that a subnet of random weights starts with bins of similar sizes. Our subnets have no such
// attribute, but each has a fixed hidden width (layers/subnets.h): residual hid = C1; simple the
// output channels of its first conv, which are its own, C2 (3K - 1). The registered builder
// passes RQSplineOptions::temperature = sqrt(that width), as nflows would with a subnet that
// reported it.
//
// At a zero-initialised subnet (both subnets' last conv) the bins are equal, but the inner
// derivatives are min_d + softplus(0) = 0.694 rather than 1, so the layer does not start as the
// identity (nor is nflows' spline at zero parameters).
//
// Registered as "spline_coupling" (child name "spline"); options bins, bound, subnet,
// min_bin_width, min_bin_height, min_derivative. Not exportable to ONNX for OpenCV DNN 4.6: the
// bin search needs ops its importer lacks.

#include <memory>

#include "graph/ops/rq_spline.h"
#include "layers/flow_layer.h"
#include "layers/subnets.h"

namespace flowclas {

template <typename T>
class SplineCoupling : public FlowLayerBase<SplineCoupling<T>, T> {
 public:
  // The subnet maps C1 channels to C2 (3K - 1); spline.temperature divides its width and height
  // logits (the builder's sqrt(hidden), see above).
  SplineCoupling(int64_t channels, const SubnetFactory<T>& subnet, int block,
                 const RQSplineOptions& spline);

  std::string Name() const override { return "SplineCoupling"; }
  int64_t c1() const { return c1_; }
  int64_t c2() const { return c2_; }
  const RQSplineOptions& spline_options() const { return spline_; }
  const Layer<T>& subnet() const { return *subnet_; }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 private:
  // {[cond, RQS(in)], logdet} with the spline's parameters from cond (x1 forward, y1 inverse).
  template <typename X>
  FlowResult<X> Update(const X& in, const ParamList<X>& p, bool inverse, const char* who) const;

  int64_t c1_, c2_;
  RQSplineOptions spline_;
  Layer<T>* subnet_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_SPLINE_COUPLING_H_
