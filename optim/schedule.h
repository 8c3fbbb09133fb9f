#ifndef FLOWCLAS_OPTIM_SCHEDULE_H_
#define FLOWCLAS_OPTIM_SCHEDULE_H_

// The learning-rate (and beta1) schedule: a warm-up, then a cosine decay, stepped per step.
//
// With T total steps and w = warmup_fraction * T, at step k (0-based, the k-th optimizer step):
//
//   lr_0 = max_lr / start_div          lr_end = lr_0 / final_div
//   k <= w - 1:  lr = interp(lr_0, max_lr, k / (w - 1))           (linear, or cosine by option)
//   else:        lr = cos_interp(max_lr, lr_end, (k - (w-1)) / (T - 1 - (w-1)))
//   beta1 follows the same curves from beta1_max down to beta1_min and back up.
//
// cos_interp(a, b, p) = b + (a - b) (1 + cos(pi p)) / 2. These are torch's OneCycleLR phases,
// which the official FlowCLAS scheduler ("LinearWarmupCosineAnnealingLR", a OneCycleLR with a
// linear first phase) uses with pct_start 0.3, div_factor 25, final_div_factor 1e4: warm-up over
// 30% of the steps from max_lr / 25, cosine down to max_lr / 2.5e5, beta1 0.95 -> 0.85 -> 0.95.
// That is the default here (ScheduleOptions{} with max_lr and total_steps set).

#include <cstdint>

namespace flowclas {

struct ScheduleOptions {
  double max_lr = 1e-6;
  int64_t total_steps = 1000;
  double warmup_fraction = 0.3;
  double start_div = 25;    // lr at step 0 = max_lr / start_div
  double final_div = 1e4;   // lr at the last step = max_lr / start_div / final_div
  bool cosine_warmup = false;  // torch's plain OneCycleLR warms up along a cosine
  bool cycle_beta1 = true;
  double beta1_max = 0.95;
  double beta1_min = 0.85;
};

class Schedule {
 public:
  explicit Schedule(ScheduleOptions options);
  // The learning rate and beta1 for the k-th optimizer step (0-based); k must be < total_steps.
  double LearningRate(int64_t k) const;
  double Beta1(int64_t k) const;
  const ScheduleOptions& options() const { return options_; }

 private:
  // The value at step k of a curve from warm_start up to peak (warm-up) and down to end (decay).
  double Interp(int64_t k, double warm_start, double peak, double end) const;
  ScheduleOptions options_;
};

// A loss weight's factor that holds 1 before step `start` and then falls along a cosine to 0 at
// the last step: 1 for k < start, cos_interp(1, 0, (k - start) / (total - 1 - start)) after.
// The trainer's fade of the segmentation terms (TrainerOptions::segmentation_fade_start).
// Needs 0 <= start < total - 1 and 0 <= k < total.
double CosineFade(int64_t k, int64_t start, int64_t total);

}  // namespace flowclas

#endif  // FLOWCLAS_OPTIM_SCHEDULE_H_
