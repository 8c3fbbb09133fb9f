#include "graph/tape.h"

#include <algorithm>
#include <stdexcept>

#include "graph/parallel.h"
#include "graph/scalar.h"

namespace flowclas {

namespace {
thread_local int no_grad_depth = 0;
}  // namespace

NoGradScope::NoGradScope() { ++no_grad_depth; }
NoGradScope::~NoGradScope() { --no_grad_depth; }
bool NoGradScope::Active() { return no_grad_depth > 0; }

template <typename T>
void Var<T>::AccumulateGrad(const Tensor<T>& g) const {
  if (g.shape() != shape())
    ThrowShapeError("AccumulateGrad", "gradient shape differs from value shape", g.shape(), shape());
  ++node_->accumulations;
  if (!node_->grad.defined() && g.unique()) {
    node_->grad = g;  // a freshly made gradient is adopted without a copy
    return;
  }
  // One that another handle still sees (an op's g_y passed straight through, say) is copied,
  // since later contributions add into it; both passes are element-wise, so on the pool.
  const bool first = !node_->grad.defined();
  if (first) node_->grad = Tensor<T>::Uninitialized(g.shape());
  T* acc = node_->grad.data();
  const T* add = g.data();
  ParallelFor(
      g.numel(),
      [&](int64_t begin, int64_t end) {
        if (first)
          std::copy(add + begin, add + end, acc + begin);
        else
          for (int64_t i = begin; i < end; ++i) acc[i] += add[i];
      },
      kMinParallelEntries);
}

template <typename T>
Tape<T>*& Tape<T>::CurrentSlot() {
  thread_local Tape<T> thread_tape;
  thread_local Tape<T>* current = &thread_tape;
  return current;
}

template <typename T>
Tape<T>& Tape<T>::Current() {
  return *CurrentSlot();
}

template <typename T>
void Tape<T>::Record(const Var<T>& y, BackwardFn backward) {
  y.node()->requires_grad = true;
  y.node()->is_leaf = false;
  entries_.push_back({y.shared_node(), std::move(backward)});
}

template <typename T>
void Tape<T>::Backward(const Var<T>& root, const Tensor<T>& seed, const BackwardOptions& options) {
  const bool retain = options.retain_tape;
  if (!root.requires_grad())
    throw std::invalid_argument("Backward: the root does not require a gradient (nothing taped)");
  if (!seed.defined() && root.numel() != 1)
    ThrowShapeError("Backward", "a non-scalar root needs a seed gradient", root.shape());
  if (seed.defined() && seed.shape() != root.shape())
    ThrowShapeError("Backward", "seed shape differs from root shape", seed.shape(), root.shape());
  for (Entry& e : entries_) e.y->grad = Tensor<T>();
  Var<T> r = root;
  r.AccumulateGrad(seed.defined() ? seed : Tensor<T>(root.shape(), T(1)));  // copies a held seed
  for (auto it = entries_.rbegin(); it != entries_.rend(); ++it) {
    if (!it->y->grad.defined()) continue;  // does not lead to the root
    const Tensor<T> g_y = it->y->grad;
    it->backward(g_y);
    if (options.after_entry) options.after_entry();
    if (!retain) {  // free activations and intermediate gradients as soon as they are spent
      it->backward = nullptr;
      if (it->y != root.shared_node()) it->y->grad = Tensor<T>();
    }
  }
  if (!retain) entries_.clear();
}

#define FLOWCLAS_INSTANTIATE(T) \
  template class Var<T>;        \
  template class Tape<T>;
FLOWCLAS_FOR_EACH_REAL(FLOWCLAS_INSTANTIATE)
#undef FLOWCLAS_INSTANTIATE

}  // namespace flowclas
