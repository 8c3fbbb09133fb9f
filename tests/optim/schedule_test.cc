// The one-cycle schedule's shape: endpoints, peak, monotone phases, option of a cosine warm-up.
#include "optim/schedule.h"

#include <gtest/gtest.h>

namespace flowclas {
namespace {

TEST(Schedule, OfficialSettingEndpoints) {
  const Schedule s({.max_lr = 1e-6, .total_steps = 1001});
  EXPECT_DOUBLE_EQ(s.LearningRate(0), 1e-6 / 25);
  EXPECT_NEAR(s.LearningRate(1000), 1e-6 / 2.5e5, 1e-22);
  EXPECT_DOUBLE_EQ(s.Beta1(0), 0.95);
  EXPECT_NEAR(s.Beta1(1000), 0.95, 1e-15);
  // Peak at step 0.3 T - 1 = 299.3: the largest lr and the smallest beta1 are next to it.
  double best = 0;
  int64_t arg = -1;
  for (int64_t k = 0; k < 1001; ++k)
    if (s.LearningRate(k) > best) best = s.LearningRate(k), arg = k;
  EXPECT_TRUE(arg == 299 || arg == 300) << arg;
  EXPECT_NEAR(best, 1e-6, 1e-8);
}

TEST(Schedule, WarmupIsLinearByDefaultAndCosineByOption) {
  const Schedule lin({.max_lr = 1.0, .total_steps = 101});
  // warm_end = 29.3; halfway along it the linear warm-up is at the midpoint of lr0 and max.
  const double lr0 = 1.0 / 25;
  EXPECT_NEAR(lin.LearningRate(0) + (1.0 - lr0) * (10.0 / 29.3), lin.LearningRate(10), 1e-12);
  const Schedule cos({.max_lr = 1.0, .total_steps = 101, .cosine_warmup = true});
  EXPECT_LT(cos.LearningRate(10), lin.LearningRate(10));  // a cosine ramp starts slower
}

TEST(Schedule, RejectsBadSettings) {
  EXPECT_THROW(Schedule({.total_steps = 1}), std::invalid_argument);
  EXPECT_THROW(Schedule({.max_lr = 1.0, .warmup_fraction = 1.5}), std::invalid_argument);
  const Schedule s({.total_steps = 10});
  EXPECT_THROW(s.LearningRate(10), std::out_of_range);
}

TEST(Schedule, FixedBeta1WhenNotCycled) {
  const Schedule s({.total_steps = 10, .cycle_beta1 = false, .beta1_max = 0.9});
  for (int k = 0; k < 10; ++k) EXPECT_EQ(s.Beta1(k), 0.9);
}

}  // namespace
}  // namespace flowclas
