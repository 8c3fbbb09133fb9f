// The one-cycle schedule's shape: endpoints, peak, monotone phases, option of a cosine warm-up;
// and the cosine fade of a loss weight.
#include "optim/schedule.h"

#include <gtest/gtest.h>

#include <cmath>

namespace flowclas {
namespace {

TEST(Schedule, OfficialSettingEndpoints) {
  const Schedule s({.max_lr = 1e-6, .total_steps = 1001});
  // Step 0 is a + (b - a) * 0 = a exactly, a = max_lr / 25 the same division as here.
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
  for (int k = 0; k < 10; ++k) EXPECT_EQ(s.Beta1(k), 0.9);  // returned as given
}

TEST(CosineFade, HoldsThenFallsAlongACosineToZeroAtTheLastStep) {
  for (int64_t k = 0; k < 40; ++k) EXPECT_EQ(CosineFade(k, 40, 101), 1.0) << k;
  EXPECT_EQ(CosineFade(40, 40, 101), 1.0);           // (1 + cos 0) / 2: cos(0) is 1 on every libm
  EXPECT_NEAR(CosineFade(70, 40, 101), 0.5, 1e-12);  // halfway from 40 to 100
  EXPECT_NEAR(CosineFade(100, 40, 101), 0.0, 1e-12);
  for (int64_t k = 41; k < 101; ++k) EXPECT_LT(CosineFade(k, 40, 101), CosineFade(k - 1, 40, 101));
  EXPECT_NEAR(CosineFade(55, 40, 101), (1 + std::cos(M_PI / 4)) / 2, 1e-12);
}

TEST(CosineFade, RejectsAStartWithoutAFadeAndStepsOutsideTheRun) {
  EXPECT_THROW(CosineFade(0, 100, 101), std::invalid_argument);  // nothing left to fade over
  EXPECT_THROW(CosineFade(0, -1, 101), std::invalid_argument);
  EXPECT_THROW(CosineFade(101, 40, 101), std::out_of_range);
  EXPECT_THROW(CosineFade(-1, 40, 101), std::out_of_range);
}

}  // namespace
}  // namespace flowclas
