#ifndef FLOWCLAS_LAYERS_GAUSSIAN_BASE_H_
#define FLOWCLAS_LAYERS_GAUSSIAN_BASE_H_

// The learnable Gaussian base density N(mu, diag sigma^2), mu and log sigma per channel (init 0).
//
//   u = (z - mu) / sigma
//   Forward(z) = log p_Z(z) per pixel = sum_c [ -u_c^2 / 2 - log sigma_c - log(2 pi) / 2 ]
//                                                                    (B x 1 x H x W)
//   MeanLogDensity(z, with_constant) = mean_c [ -u_c^2 / 2 - log sigma_c (- log(2 pi) / 2) ]
//       the per-dimension log-density behind the anomaly score (section 6 of the method page:
//       the official score leaves the 2 pi constant out, the paper's formula keeps it).

#include "layers/layer.h"

namespace flowclas {

template <typename T>
class GaussianBase : public LayerBase<GaussianBase<T>, T> {
 public:
  explicit GaussianBase(int64_t channels);
  std::string Name() const override { return "GaussianBase"; }

  template <typename X>
  X Apply(const X& z, const ParamList<X>& p) const;
  template <typename X>
  X MeanLogDensity(const X& z, const ParamList<X>& p, bool with_constant) const;
  Tensor<T> MeanLogDensity(const Tensor<T>& z, bool with_constant) const;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_GAUSSIAN_BASE_H_
