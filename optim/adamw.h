#ifndef FLOWCLAS_OPTIM_ADAMW_H_
#define FLOWCLAS_OPTIM_ADAMW_H_

// AdamW (Loshchilov & Hutter): Adam with weight decay decoupled from the gradient, exactly as
// torch.optim.AdamW computes it. Per parameter p with gradient g at its t-th update (1-based):
//
//   p <- p (1 - lr wd)                       decoupled decay (0 for flow parameters, norms, biases)
//   m <- b1 m + (1 - b1) g                   v <- b2 v + (1 - b2) g^2
//   p <- p - lr / (1 - b1^t) * m / (sqrt(v) / sqrt(1 - b2^t) + eps)
//
// Parameters come in groups, each with its own weight decay (FlowCLAS decays only the heads and
// the base's mu, log sigma) and, optionally, a factor on the learning rate per parameter. The
// schedule (optim/schedule.h) sets lr and b1 before each Step().
//
// t counts each parameter's own updates, as torch keeps state["step"] per parameter: a parameter
// that has no gradient in a step (a frozen one, say: TrainerOptions::head_warmup_steps) is not
// updated and its t does not advance, so its first real update is bias-corrected as a first one.
//
//   AdamW<float> opt({{decay_params, 1e-5}, {other_params, 0.0}}, {.lr = 1e-6});
//   ... Backward(loss); opt.Step(); opt.ZeroGrad();
//
// Step() first checks every gradient; a NaN or Inf anywhere throws NonFiniteError naming the
// parameter, and no parameter or moment is touched.

#include <stdexcept>
#include <string>
#include <vector>

#include "graph/archive.h"
#include "graph/non_finite_error.h"  // NonFiniteError (shared with losses/)
#include "graph/variable.h"

namespace flowclas {

struct AdamWOptions {
  double lr = 1e-3;      // overwritten per step by a schedule
  double beta1 = 0.9;    // overwritten per step when the schedule cycles momentum
  double beta2 = 0.999;
  double eps = 1e-8;
};

template <typename T>
struct ParamGroup {
  std::vector<Var<T>> params;
  double weight_decay = 0;
  // Per parameter, a factor on the schedule's lr (for the step and the decay); empty: all 1.
  // FlowCLAS uses it to let the heads learn faster than the flow (TrainerOptions::head_lr_scale).
  std::vector<double> lr_scales;
};

template <typename T>
class AdamW {
 public:
  AdamW(std::vector<ParamGroup<T>> groups, AdamWOptions options = {});

  void set_lr(double lr) { options_.lr = lr; }
  void set_beta1(double beta1) { options_.beta1 = beta1; }
  double lr() const { return options_.lr; }
  double beta1() const { return options_.beta1; }
  int64_t step() const { return step_; }  // Step() calls
  // The updates parameter `index` of group `group` has had (its t).
  int64_t parameter_steps(size_t group, size_t index) const { return t_.at(group).at(index); }

  // One update of every parameter that has a gradient (parameters without one are skipped, as
  // torch does for p.grad is None).
  void Step();
  void ZeroGrad();

  // Moments, step counts, lr and betas. Load checks that the parameter shapes still match; a
  // state without per-parameter counts (written before they existed, when every parameter had
  // a gradient at every step) gives every parameter the step count.
  Archive State() const;
  void LoadState(const Archive& state);

 private:
  std::vector<ParamGroup<T>> groups_;
  AdamWOptions options_;
  std::vector<std::vector<Tensor<T>>> m_, v_;
  std::vector<std::vector<int64_t>> t_;  // per parameter, its updates
  int64_t step_ = 0;
};

}  // namespace flowclas

#endif  // FLOWCLAS_OPTIM_ADAMW_H_
