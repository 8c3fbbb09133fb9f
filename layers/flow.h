#ifndef FLOWCLAS_LAYERS_FLOW_H_
#define FLOWCLAS_LAYERS_FLOW_H_

// Flow: a sequence of registered flow layers, as a flow spec gives it (layers/flow_spec.h); by
// default L blocks of  Actnorm -> Permutation -> AffineCoupling  (the official FlowCLAS flow).
//
//   z, logdet = Flow.Forward(x)        logdet = sum over the 3L layers' per-pixel maps
//   x, -logdet = Flow.Inverse(z)       the layers inverted in reverse order (exact)
//
// Invertible backward (FlowOptions::invertible_backward, the memory mode): a taped Forward keeps
// no activation of any layer, only z. Its backward walks the layers from the last to the first and
// for each one rebuilds the layer's input from its output with the exact Inverse, re-runs that one
// layer on a scoped tape (graph/tape.h TapeScope) and back-propagates through it: activation
// memory is that of one layer instead of 3L, for about one more forward pass of compute. The
// gradients equal the stored mode's up to the rounding of the reconstruction (tested in
// tests/layers/flow_memory_mode_test.cc). It relies on every layer being a deterministic
// function of (x, parameters) — true for the layers here (GroupNorm subnets normalise per image).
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
#include "layers/flow_spec.h"
#include "layers/subnets.h"

namespace flowclas {

struct FlowOptions {
  int64_t channels = 768;
  // The flow: a flow spec or a named flow (layers/named_flows.h). Empty: the official flow of
  // `blocks`, `subnet` and `coupling`, which is also what named flows such as glow take them from.
  std::string spec;
  int blocks = 16;                   // L
  SubnetKind subnet = SubnetKind::kResidual;  // [official]
  CouplingOptions coupling;                   // clamp 2, c tanh(s)
  uint64_t seed = 0;  // permutations (seed + block) and initial weights (the model's heads too)
  bool invertible_backward = false;  // the memory mode (see above)
};

template <typename T>
class Flow : public FlowLayerBase<Flow<T>, T> {
 public:
  // Throws FlowSpecError on a bad spec or a layer that cannot take options.channels.
  explicit Flow(const FlowOptions& options);
  // A flow of the given layers, in order (tests and custom flows); it has no spec.
  explicit Flow(std::vector<std::unique_ptr<FlowLayer<T>>> layers);

  std::string Name() const override { return "Flow"; }
  void InitializeFromData(const Tensor<T>& x) override;
  size_t num_layers() const { return layers_.size(); }
  bool invertible_backward() const { return invertible_backward_; }
  void set_invertible_backward(bool on) { invertible_backward_ = on; }
  const FlowLayer<T>& layer(size_t i) const { return *layers_[i]; }
  // Layer i's registered type name ("affine_coupling"); "" in a flow built from layers.
  const std::string& layer_type(size_t i) const { return types_[i]; }
  // The canonical spec (layers/flow_spec.h); "" in a flow built from layers.
  const std::string& spec_text() const { return spec_text_; }

  template <typename X>
  FlowResult<X> ApplyForward(const X& x, const ParamList<X>& p) const;
  template <typename X>
  FlowResult<X> ApplyInverse(const X& y, const ParamList<X>& p) const;

 private:
  FlowResult<Var<T>> ForwardWithInvertibleBackward(const Var<T>& x,
                                                   const ParamList<Var<T>>& p) const;
  // One layer's vector-Jacobian product at input x (recomputed on a scoped tape): accumulates
  // into the parameters' gradients and returns d/dx of <y, g_y> + <logdet, g_logdet>.
  Tensor<T> LayerBackward(size_t i, const Tensor<T>& x, const ParamList<Var<T>>& p,
                          const Tensor<T>& g_y, const Tensor<T>& g_logdet) const;

  std::vector<FlowLayer<T>*> layers_;
  std::vector<std::string> types_;
  std::string spec_text_;
  bool invertible_backward_ = false;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_FLOW_H_
