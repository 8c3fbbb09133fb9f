#include "optim/schedule.h"

#include <cmath>
#include <stdexcept>
#include <string>

namespace flowclas {

namespace {
double CosInterp(double a, double b, double p) { return b + (a - b) * (1 + std::cos(M_PI * p)) / 2; }
double LinInterp(double a, double b, double p) { return a + (b - a) * p; }
}  // namespace

Schedule::Schedule(ScheduleOptions options) : options_(options) {
  if (options_.total_steps < 2)
    throw std::invalid_argument("Schedule: total_steps must be at least 2, got " +
                                std::to_string(options_.total_steps));
  if (!(options_.warmup_fraction > 0 && options_.warmup_fraction < 1))
    throw std::invalid_argument("Schedule: warmup_fraction must lie in (0, 1)");
  if (options_.max_lr <= 0) throw std::invalid_argument("Schedule: max_lr must be positive");
}

double Schedule::Interp(int64_t k, double warm_start, double peak, double end) const {
  if (k < 0 || k >= options_.total_steps)
    throw std::out_of_range("Schedule: step " + std::to_string(k) + " outside [0, " +
                            std::to_string(options_.total_steps) + ")");
  // As torch's OneCycleLR: the warm-up phase ends at step w - 1 (a float), the decay at T - 1.
  const double warm_end = options_.warmup_fraction * static_cast<double>(options_.total_steps) - 1;
  const double last = static_cast<double>(options_.total_steps - 1);
  const double x = static_cast<double>(k);
  if (x <= warm_end) {
    const double p = warm_end > 0 ? x / warm_end : 1.0;
    return options_.cosine_warmup ? CosInterp(warm_start, peak, p) : LinInterp(warm_start, peak, p);
  }
  return CosInterp(peak, end, (x - warm_end) / (last - warm_end));
}

double Schedule::LearningRate(int64_t k) const {
  const double lr0 = options_.max_lr / options_.start_div;
  return Interp(k, lr0, options_.max_lr, lr0 / options_.final_div);
}

double Schedule::Beta1(int64_t k) const {
  if (!options_.cycle_beta1) return options_.beta1_max;
  return Interp(k, options_.beta1_max, options_.beta1_min, options_.beta1_max);
}

double CosineFade(int64_t k, int64_t start, int64_t total) {
  if (start < 0 || start >= total - 1)
    throw std::invalid_argument("CosineFade: start " + std::to_string(start) + " must lie in [0, " +
                                std::to_string(total - 1) + ")");
  if (k < 0 || k >= total)
    throw std::out_of_range("CosineFade: step " + std::to_string(k) + " outside [0, " +
                            std::to_string(total) + ")");
  if (k < start) return 1.0;
  return CosInterp(1.0, 0.0,
                   static_cast<double>(k - start) / static_cast<double>(total - 1 - start));
}

}  // namespace flowclas
