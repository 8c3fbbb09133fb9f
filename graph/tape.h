#ifndef FLOWCLAS_GRAPH_TAPE_H_
#define FLOWCLAS_GRAPH_TAPE_H_

// The reverse-mode tape.
//
// Every taped op that has an input requiring a gradient appends one entry: its output node and a
// backward closure g_y -> (accumulate g_x into each input). The order of creation is a topological
// order, so Backward() walks the entries in reverse with no recursion and no graph search.
//
//   Var<float> w = Var<float>::Parameter(...);
//   Var<float> loss = Mean(Square(Sub(MatMul(x, w), y)));
//   Backward(loss);          // w.grad() now holds d loss / d w; the tape is cleared
//
// Inside a NoGradScope nothing is recorded and no output requires a gradient (inference keeps no
// activations). There is one tape per scalar type and thread; a TapeScope swaps in a fresh one
// for a while, so a backward closure can record and run a nested reverse pass of its own (the
// flow's invertible backward recomputes a block that way) without touching the outer tape.
//
// Writing an op (see graph/ops/ for many): compute the value, then
//   Var<T> y(std::move(value));
//   if (NeedsGrad(a, b)) Record(y, [a, b](const Tensor<T>& g_y) { ... a.AccumulateGrad(..) ... });
// Capture only what the backward needs (Var handles share storage; capturing one is cheap).

#include <functional>
#include <memory>
#include <vector>

#include "graph/variable.h"

namespace flowclas {

// While alive, ops record nothing on any tape of this thread.
class NoGradScope {
 public:
  NoGradScope();
  ~NoGradScope();
  NoGradScope(const NoGradScope&) = delete;
  NoGradScope& operator=(const NoGradScope&) = delete;
  static bool Active();
};

struct BackwardOptions {
  // Keep the tape so Backward can run again (after clearing gradients) over the same graph.
  bool retain_tape = false;
  // Called on the calling thread after each entry of this pass has run its backward (entries that
  // do not lead to the root are skipped without a call). Nested passes (a TapeScope's Backward
  // inside a closure) take their own options, so it sees only this pass's entries, each complete.
  // The data-parallel gradient reducer (train/gradient_reducer.h) starts its allreduces from it.
  std::function<void()> after_entry;
};

template <typename T>
class Tape {
 public:
  using BackwardFn = std::function<void(const Tensor<T>& g_y)>;

  static Tape& Current();  // this thread's tape for scalar T (the innermost TapeScope's)

  void Record(const Var<T>& y, BackwardFn backward);
  size_t size() const { return entries_.size(); }
  void Clear() { entries_.clear(); }

  // Propagates `seed` (d root / d root, ones when undefined) from `root` back through every entry.
  void Backward(const Var<T>& root, const Tensor<T>& seed, const BackwardOptions& options);

 private:
  struct Entry {
    std::shared_ptr<VarNode<T>> y;
    BackwardFn backward;
  };
  std::vector<Entry> entries_;

  template <typename U>
  friend class TapeScope;
  static Tape*& CurrentSlot();
};

// While alive, ops of scalar T on this thread record on a fresh tape of this scope's own; the
// enclosing tape, untouched, is current again afterwards. Gradients still accumulate into the
// Vars themselves, so parameters reached by a nested Backward get their share as usual.
template <typename T>
class TapeScope {
 public:
  TapeScope() : previous_(Tape<T>::CurrentSlot()) { Tape<T>::CurrentSlot() = &tape_; }
  ~TapeScope() { Tape<T>::CurrentSlot() = previous_; }
  TapeScope(const TapeScope&) = delete;
  TapeScope& operator=(const TapeScope&) = delete;

 private:
  Tape<T> tape_;
  Tape<T>* previous_;
};

// True when recording is on and any of the inputs requires a gradient.
template <typename... Vs>
bool NeedsGrad(const Vs&... inputs) {
  return !NoGradScope::Active() && (... || inputs.requires_grad());
}

// Marks y as an op result that requires a gradient and appends its backward to the tape.
template <typename T>
void Record(Var<T>& y, typename Tape<T>::BackwardFn backward) {
  Tape<T>::Current().Record(y, std::move(backward));
}

// Record for an op with two outputs y1, y2 made together: backward(g_y1, g_y2) runs once, with
// an undefined tensor for an output that received no gradient. y1 and y2 must be the op's last
// results, made just now (so no entry sits between their two records).
//   Record(y1, A) then Record(y2, B): the reverse pass reaches B first, when y2's gradient is
//   complete; B keeps g_y2 for A, or runs the backward itself when y1 has no gradient (A is
//   then skipped by the pass).
template <typename T>
void RecordPair(Var<T>& y1, Var<T>& y2,
                std::function<void(const Tensor<T>& g_y1, const Tensor<T>& g_y2)> backward) {
  auto kept = std::make_shared<Tensor<T>>();
  auto shared = std::make_shared<decltype(backward)>(std::move(backward));
  Record(y1, [kept, shared](const Tensor<T>& g_y1) {
    const Tensor<T> g_y2 = std::move(*kept);
    *kept = Tensor<T>();  // a retained tape's next pass must not see this one's g_y2
    (*shared)(g_y1, g_y2);
  });
  Record(y2, [kept, shared, y1](const Tensor<T>& g_y2) {
    if (y1.grad().defined())
      *kept = g_y2;
    else
      (*shared)(Tensor<T>(), g_y2);
  });
}

// Reverse pass from `root`. A non-scalar root needs a seed of its shape (the vector in J^T g).
// Gradients of intermediate values are reset first, so a retained tape gives the same result twice.
template <typename T>
void Backward(const Var<T>& root, const BackwardOptions& options = {}) {
  Tape<T>::Current().Backward(root, Tensor<T>(), options);
}
template <typename T>
void Backward(const Var<T>& root, const Tensor<T>& seed, const BackwardOptions& options = {}) {
  Tape<T>::Current().Backward(root, seed, options);
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_TAPE_H_
