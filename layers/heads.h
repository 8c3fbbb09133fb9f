#ifndef FLOWCLAS_LAYERS_HEADS_H_
#define FLOWCLAS_LAYERS_HEADS_H_

// The two heads that read the flow's output z during training (inference uses neither).
//
// ProjectionHead (contrastive term):  e = L2Normalize_c( 1x1 conv C -> C'(z) )
//   C' = 128, with bias, weight Kaiming-normal (fan_out), bias 0 [official].
//
// SegmentationHead (auxiliary segmentation):
//   logits = 1x1 conv (C/2 -> K)( ReLU( BatchNorm( 3x3 conv (C -> C/2)(z) ) ) )
//   convs with bias and torch's default init; BatchNorm uses batch statistics in training
//   (over the mix and the outlier images together, as the official code runs it).

#include <random>

#include "layers/conv2d_layer.h"
#include "layers/norm_layers.h"

namespace flowclas {

template <typename T>
class ProjectionHead : public LayerBase<ProjectionHead<T>, T> {
 public:
  ProjectionHead(int64_t channels, int64_t projection_channels, std::mt19937_64* rng);
  std::string Name() const override { return "ProjectionHead"; }
  template <typename X>
  X Apply(const X& z, const ParamList<X>& p) const;

 private:
  Conv2dLayer<T>* conv_;
};

template <typename T>
class SegmentationHead : public LayerBase<SegmentationHead<T>, T> {
 public:
  SegmentationHead(int64_t channels, int64_t num_classes, std::mt19937_64* rng);
  std::string Name() const override { return "SegmentationHead"; }
  void set_training(bool training) { bn_->set_training(training); }
  void set_sync(const CrossProcessSum* sum) { bn_->set_sync(sum); }  // synchronised BatchNorm
  int64_t num_classes() const { return num_classes_; }
  template <typename X>
  X Apply(const X& z, const ParamList<X>& p) const;

 private:
  int64_t num_classes_;
  Conv2dLayer<T>* conv1_;
  BatchNormLayer<T>* bn_;
  Conv2dLayer<T>* conv2_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_HEADS_H_
