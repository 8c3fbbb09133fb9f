#ifndef FLOWCLAS_GRAPH_VARIABLE_H_
#define FLOWCLAS_GRAPH_VARIABLE_H_

// Var<T>: a node of the define-by-run graph — a value, its gradient, and whether it needs one.
//
// A Var is a handle (copies share the node). Three kinds exist:
//   * constants:   Var<float>(tensor)               — no gradient (frozen features, labels)
//   * parameters:  Var<float>::Parameter(tensor)    — leaves whose .grad() accumulates
//   * op results:  made by taped ops (graph/ops/*.h) — requires_grad() when any input does
// Gradients are accumulated (+=) by Backward() (graph/tape.h), never overwritten: a value used twice
// gets both contributions. Call ZeroGrad() on parameters between steps.

#include <algorithm>
#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "graph/tensor.h"

namespace flowclas {

template <typename T>
struct VarNode {
  Tensor<T> value;
  Tensor<T> grad;  // undefined until something flows into it
  bool requires_grad = false;
  bool is_leaf = true;  // false for values produced by a recorded op
  int64_t accumulations = 0;  // AccumulateGrad and GradBuffer calls, ever (see Var::accumulations)
  std::string name;
};

template <typename T>
class Var {
 public:
  Var() = default;
  explicit Var(Tensor<T> value, bool requires_grad = false)
      : node_(std::make_shared<VarNode<T>>()) {
    node_->value = std::move(value);
    node_->requires_grad = requires_grad;
  }
  static Var Parameter(Tensor<T> value, std::string name = "") {
    Var v(std::move(value), true);
    v.node_->name = std::move(name);
    return v;
  }

  bool defined() const { return node_ != nullptr; }
  const Tensor<T>& value() const { return node_->value; }
  // In-place access for optimizers and initialisers; never use it on a value the tape saved.
  Tensor<T>& mutable_value() { return node_->value; }
  const Shape& shape() const { return node_->value.shape(); }
  int64_t numel() const { return node_->value.numel(); }
  bool requires_grad() const { return node_ && node_->requires_grad; }
  // Freezes (false) or unfreezes a leaf: the ops recorded while it is frozen treat it as a
  // constant, so no gradient reaches it and no backward runs for it alone. Leaves only (an op's
  // result requires a gradient exactly when one of its inputs does).
  void set_requires_grad(bool requires_grad) const {
    if (!node_->is_leaf) throw std::logic_error("Var::set_requires_grad: not a leaf");
    node_->requires_grad = requires_grad;
  }
  bool is_leaf() const { return node_->is_leaf; }
  const std::string& name() const { return node_->name; }

  // The accumulated gradient; undefined when nothing has flowed into this Var yet.
  const Tensor<T>& grad() const { return node_->grad; }
  bool has_grad() const { return node_->grad.defined(); }
  void ZeroGrad() const { node_->grad = Tensor<T>(); }

  // For backward closures: the gradient buffer, allocated zero-filled on first use, to accumulate
  // into. Gradients of Vars that do not require one are never requested. (Var is a handle, so
  // these are const: they change the shared node, not the handle.)
  Tensor<T>& GradBuffer() const {
    ++node_->accumulations;
    if (!node_->grad.defined()) node_->grad = Tensor<T>(node_->value.shape());
    return node_->grad;
  }
  // grad += g (g must have this Var's shape). Takes g's storage when there is no gradient yet.
  void AccumulateGrad(const Tensor<T>& g) const;
  // How many times AccumulateGrad or GradBuffer has been called on this Var: every write into a
  // gradient goes through one of them, so a change means a contribution arrived (ZeroGrad does not
  // reset it). train/gradient_reducer.h counts a parameter's contributions per backward with it.
  int64_t accumulations() const { return node_->accumulations; }

  VarNode<T>* node() const { return node_.get(); }
  const std::shared_ptr<VarNode<T>>& shared_node() const { return node_; }

 private:
  std::shared_ptr<VarNode<T>> node_;
};

// Whether `v` is one of `vars` (the same node, not an equal value): e.g. "is this parameter one of
// the model's heads?".
template <typename T>
bool Contains(const std::vector<Var<T>>& vars, const Var<T>& v) {
  return std::any_of(vars.begin(), vars.end(),
                     [&v](const Var<T>& x) { return x.node() == v.node(); });
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_VARIABLE_H_
