#ifndef FLOWCLAS_LAYERS_FLOW_H_
#define FLOWCLAS_LAYERS_FLOW_H_

// Flow: L blocks of  Actnorm -> Permutation -> AffineCoupling  (the official FlowCLAS flow).
//
//   z, logdet = Flow.Forward(x)        logdet = sum over the 3L layers' per-pixel maps
//   x, -logdet = Flow.Inverse(z)       the layers inverted in reverse order (exact)
//
// InitializeFromData(x) runs the data-dependent Actnorm init block by block: each Actnorm is
// initialised on its own input, i.e. x passed (without the tape) through the blocks before it.
// Parameters: per block with the residual subnet at C = 768, 3,098,880 (subnet) + 1,536 (Actnorm);
// the flow at L = 16 has 49,606,656.

#include <memory>
#include <random>
#include <string>
#include <vector>

#include "layers/affine_coupling.h"

namespace flowclas {

struct FlowOptions {
  int64_t channels = 768;
  int blocks = 16;                   // L
  std::string subnet = "residual";   // or "simple"
  CouplingOptions coupling;          // clamp 2, c tanh(s)
  uint64_t seed = 0;                 // permutations (seed + block) and initial weights
};

template <typename T>
class Flow : public FlowLayerBase<Flow<T>, T> {
 public:
  explicit Flow(const FlowOptions& options);
  // A flow of the given layers, in order (tests and custom flows).
  explicit Flow(std::vector<std::unique_ptr<FlowLayer<T>>> layers);

  std::string Name() const override { return "Flow"; }
  void InitializeFromData(const Tensor<T>& x) override;
  size_t num_layers() const { return layers_.size(); }
  const FlowLayer<T>& layer(size_t i) const { return *layers_[i]; }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 private:
  std::vector<FlowLayer<T>*> layers_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_FLOW_H_
