#ifndef FLOWCLAS_LAYERS_NORM_LAYERS_H_
#define FLOWCLAS_LAYERS_NORM_LAYERS_H_

// The normalisations of graph/ops/norm_layers.h as layers with learnable per-channel affine
// parameters "weight" (init 1) and "bias" (init 0), as torch initialises them.
//
//   ChannelLayerNormLayer  FlowCLAS' input LayerNorm: each pixel over its C channels
//   GroupNormLayer         the residual subnet's GroupNorm(1, C): each sample over C, H, W
//   BatchNormLayer         the segmentation head's BatchNorm2d: batch statistics in training
//                          (updating the running averages, which are saved), running averages in
//                          evaluation (set_training(false)); set_sync makes the training
//                          statistics those of the global batch of a data-parallel run

#include "graph/ops/norm_layers.h"
#include "layers/layer.h"

namespace flowclas {

template <typename T>
class ChannelLayerNormLayer : public LayerBase<ChannelLayerNormLayer<T>, T> {
 public:
  explicit ChannelLayerNormLayer(int64_t channels, double eps = 1e-5);
  std::string Name() const override { return "LayerNorm"; }
  template <typename X>
  X Apply(const X& x, const ParamList<X>& p) const;

 private:
  double eps_;
};

template <typename T>
class GroupNormLayer : public LayerBase<GroupNormLayer<T>, T> {
 public:
  // relu: the layer is Relu(GroupNorm(x)), fused (GroupNormRelu in graph/ops/norm_layers.h).
  explicit GroupNormLayer(int64_t channels, int groups = 1, double eps = 1e-5, bool relu = false);
  std::string Name() const override { return "GroupNorm"; }
  template <typename X>
  X Apply(const X& x, const ParamList<X>& p) const;

 private:
  int groups_;
  double eps_;
  bool relu_;
};

template <typename T>
class BatchNormLayer : public LayerBase<BatchNormLayer<T>, T> {
 public:
  explicit BatchNormLayer(int64_t channels, BatchNormOptions options = {});
  std::string Name() const override { return "BatchNorm"; }
  void set_training(bool training) { options_.training = training; }
  bool training() const { return options_.training; }
  // Synchronised BatchNorm over the processes of a data-parallel run (graph/ops/norm_layers.h);
  // null: this process's batch alone. `sum` must outlive the calls.
  void set_sync(const CrossProcessSum* sum) { options_.sync = sum; }
  const BatchNormState<T>& state() const { return state_; }

  // Training-mode calls on taped or plain values update the running averages; jets never do.
  template <typename X>
  X Apply(const X& x, const ParamList<X>& p) const;

 protected:
  void SaveExtraState(Archive* archive, const std::string& prefix) const override;
  void LoadExtraState(const Archive& archive, const std::string& prefix, bool commit) override;

 private:
  BatchNormOptions options_;
  mutable BatchNormState<T> state_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_NORM_LAYERS_H_
