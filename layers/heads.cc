#include "layers/heads.h"

#include "graph/ops/normalize.h"
#include "graph/ops/pointwise.h"

namespace flowclas {

template <typename T>
ProjectionHead<T>::ProjectionHead(int64_t channels, int64_t projection_channels,
                                  std::mt19937_64* rng) {
  conv_ = this->AddChild("conv", std::make_unique<Conv2dLayer<T>>(
                                     Conv2dLayerOptions{.in_channels = channels,
                                                        .out_channels = projection_channels,
                                                        .kernel = 1,
                                                        .init = ConvInit::kKaimingNormalFanOut},
                                     rng));
}

template <typename T>
template <typename X>
X ProjectionHead<T>::Apply(const X& z, const ParamList<X>& p) const {
  return L2Normalize(conv_->Forward(z, this->ChildParams(p, 0)), 1);
}

template <typename T>
SegmentationHead<T>::SegmentationHead(int64_t channels, int64_t num_classes, std::mt19937_64* rng)
    : num_classes_(num_classes) {
  const int64_t mid = channels / 2;
  conv1_ = this->AddChild("conv1", std::make_unique<Conv2dLayer<T>>(
                                       Conv2dLayerOptions{.in_channels = channels,
                                                          .out_channels = mid,
                                                          .kernel = 3},
                                       rng));
  bn_ = this->AddChild("bn", std::make_unique<BatchNormLayer<T>>(mid));
  conv2_ = this->AddChild("conv2", std::make_unique<Conv2dLayer<T>>(
                                       Conv2dLayerOptions{.in_channels = mid,
                                                          .out_channels = num_classes,
                                                          .kernel = 1},
                                       rng));
}

template <typename T>
template <typename X>
X SegmentationHead<T>::Apply(const X& z, const ParamList<X>& p) const {
  const X h = bn_->Forward(conv1_->Forward(z, this->ChildParams(p, 0)), this->ChildParams(p, 1));
  return conv2_->Forward(Relu(h), this->ChildParams(p, 2));
}

FLOWCLAS_INSTANTIATE_LAYER(ProjectionHead)
FLOWCLAS_INSTANTIATE_LAYER(SegmentationHead)

}  // namespace flowclas
