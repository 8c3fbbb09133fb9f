#ifndef FLOWCLAS_LAYERS_ACTNORM_H_
#define FLOWCLAS_LAYERS_ACTNORM_H_

// Actnorm (Glow): a per-channel affine normalisation with data-dependent initialisation.
//
//   y = (x - b) * exp(-log_s)            b, log_s: 1 x C x 1 x 1   (ChannelAffine, one fused op)
//   logdet per pixel = -sum_c log_s_c    inverse: x = y * exp(log_s) + b
//
// InitializeFromData(x) sets, from the first training batch (in FlowCLAS the B mix and the B
// outlier feature maps together, through the layers before this one):
//   b = mean of x over (B, H, W),  log_s = log(unbiased std over (B, H, W))   [official: no eps]
// A channel whose std is ~0 (below 1e-12) gets the mean std of the other channels, with a warning
// (1 if every channel is constant). Whether the init has run is saved with the layer.

#include "layers/flow_layer.h"

namespace flowclas {

template <typename T>
class Actnorm : public FlowLayerBase<Actnorm<T>, T> {
 public:
  explicit Actnorm(int64_t channels);

  std::string Name() const override { return "Actnorm"; }
  void InitializeFromData(const Tensor<T>& x) override;
  bool initialised() const { return initialised_; }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 protected:
  void SaveExtraState(Archive* archive, const std::string& prefix) const override;
  void LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) override;

 private:
  int64_t channels_;
  Var<T> b_, log_s_;
  bool initialised_ = false;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_ACTNORM_H_
