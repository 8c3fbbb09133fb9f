// AdamW + the official schedule against a PyTorch trajectory (tests/reference/make_optim_fixtures.py),
// parameter groups, non-finite gradients, state save/load.
#include "optim/adamw.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "optim/schedule.h"
#include "tests/json_fixtures.h"
#include "tests/temp_path.h"

namespace flowclas {
namespace {

using testing::JsonFixture;
using testing::TensorOf;

// g = 2 (p - target) + 0.1 sin(3 p), as the fixture script.
template <typename T>
void SetGrad(const Var<T>& p, const Tensor<T>& target) {
  p.ZeroGrad();
  Tensor<T>& g = p.GradBuffer();
  for (int64_t i = 0; i < g.numel(); ++i)
    g[i] = 2 * (p.value()[i] - target[i]) + static_cast<T>(0.1) * std::sin(3 * p.value()[i]);
}

template <typename T>
void FollowTrajectory(double tol) {
  const nlohmann::json& fx = JsonFixture("adamw_schedule.json");
  const Shape sd{2, 3}, sp{4};
  Var<T> decay = Var<T>::Parameter(TensorOf<T>(fx["init"]["decay"], sd), "decay");
  Var<T> plain = Var<T>::Parameter(TensorOf<T>(fx["init"]["plain"], sp), "plain");
  const Tensor<T> td = TensorOf<T>(fx["init"]["target_decay"], sd);
  const Tensor<T> tp = TensorOf<T>(fx["init"]["target_plain"], sp);
  AdamW<T> opt({{{decay}, fx["weight_decay"].get<double>()}, {{plain}, 0.0}}, {.beta2 = 0.999, .eps = 1e-8});
  ScheduleOptions so;
  so.max_lr = fx["max_lr"];
  so.total_steps = fx["total_steps"];
  const Schedule schedule(so);
  int k = 0;
  for (const auto& step : fx["steps"]) {
    EXPECT_NEAR(schedule.LearningRate(k), step["lr"].get<double>(), 1e-15 + 1e-12 * so.max_lr) << k;
    EXPECT_NEAR(schedule.Beta1(k), step["beta1"].get<double>(), 1e-12) << k;
    opt.set_lr(schedule.LearningRate(k));
    opt.set_beta1(schedule.Beta1(k));
    SetGrad(decay, td);
    SetGrad(plain, tp);
    opt.Step();
    for (int i = 0; i < 6; ++i) EXPECT_NEAR(decay.value()[i], step["decay"][i].get<double>(), tol) << k;
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(plain.value()[i], step["plain"][i].get<double>(), tol) << k;
    ++k;
  }
  EXPECT_EQ(k, 20);
}

TEST(AdamW, MatchesPyTorchTrajectoryInDouble) { FollowTrajectory<double>(1e-10); }
TEST(AdamW, MatchesPyTorchTrajectoryInFloat) { FollowTrajectory<float>(2e-5); }

TEST(AdamW, WeightDecayOnlyInItsGroup) {
  // With a zero gradient, Adam's step is 0, so only the decoupled decay moves a parameter.
  Var<double> a = Var<double>::Parameter(Tensor<double>(Shape{3}, 1.0), "a");
  Var<double> b = Var<double>::Parameter(Tensor<double>(Shape{3}, 1.0), "b");
  AdamW<double> opt({{{a}, 0.5}, {{b}, 0.0}}, {.lr = 0.1});
  a.GradBuffer();
  b.GradBuffer();
  opt.Step();
  // The update is 1 * (1 - lr * wd) - 0: the same two roundings as the expression.
  EXPECT_DOUBLE_EQ(a.value()[0], 1.0 - 0.1 * 0.5);
  EXPECT_DOUBLE_EQ(b.value()[0], 1.0);
}

TEST(AdamW, AnLrScaleIsThatParametersOwnLearningRate) {
  // a at scale 3 in a shared group follows exactly the trajectory of a alone at 3x the lr, decay
  // included; b at scale 1 that of b alone at the lr.
  auto make = [](const char* name) {
    return Var<double>::Parameter(Tensor<double>(Shape{2}, std::vector<double>{0.5, -1.0}), name);
  };
  Var<double> a = make("a"), b = make("b"), a_alone = make("a"), b_alone = make("b");
  AdamW<double> shared({{{a, b}, 0.1, {3.0, 1.0}}}, {.lr = 0.01});
  AdamW<double> fast({{{a_alone}, 0.1}}, {.lr = 0.03});
  AdamW<double> slow({{{b_alone}, 0.1}}, {.lr = 0.01});
  const Tensor<double> target(Shape{2}, 2.0);
  for (int step = 0; step < 5; ++step) {
    for (const Var<double>& p : {a, b, a_alone, b_alone}) SetGrad(p, target);
    shared.Step();
    fast.Step();
    slow.Step();
    // The same arithmetic on both sides, so in fact bit for bit on any CPU: a's lr, 0.01 * 3.0,
    // rounds to the double 0.03 itself, and b's, 0.01 * 1.0, is 0.01.
    for (int i = 0; i < 2; ++i) {
      EXPECT_DOUBLE_EQ(a.value()[i], a_alone.value()[i]) << step;
      EXPECT_DOUBLE_EQ(b.value()[i], b_alone.value()[i]) << step;
    }
  }
  EXPECT_NE(a.value()[0], b.value()[0]);
}

TEST(AdamW, LrScalesMustMatchTheGroupAndBePositive) {
  Var<double> a = Var<double>::Parameter(Tensor<double>(Shape{1}, 1.0), "a");
  EXPECT_THROW(AdamW<double>({{{a}, 0.0, {1.0, 2.0}}}), std::invalid_argument);
  EXPECT_THROW(AdamW<double>({{{a}, 0.0, {0.0}}}), std::invalid_argument);
  EXPECT_NO_THROW(AdamW<double>({{{a}, 0.0, {2.0}}}));
}

TEST(AdamW, NonFiniteGradientLeavesParametersUntouched) {
  Var<double> a = Var<double>::Parameter(Tensor<double>(Shape{2}, 1.0), "flow.0.actnorm.log_s");
  Var<double> b = Var<double>::Parameter(Tensor<double>(Shape{2}, 2.0), "mu");
  AdamW<double> opt({{{a, b}, 0.1}}, {.lr = 0.1});
  a.GradBuffer().Fill(1.0);
  b.GradBuffer()[1] = std::numeric_limits<double>::quiet_NaN();
  try {
    opt.Step();
    FAIL() << "expected NonFiniteError";
  } catch (const NonFiniteError& e) {
    EXPECT_NE(std::string(e.what()).find("'mu'"), std::string::npos) << e.what();
  }
  EXPECT_EQ(a.value()[0], 1.0);
  EXPECT_EQ(b.value()[0], 2.0);
  EXPECT_EQ(opt.step(), 0);
}

TEST(AdamW, StateRoundTripContinuesIdentically) {
  auto make = [](double v) { return Var<double>::Parameter(Tensor<double>(Shape{3}, v), "p"); };
  Var<double> p1 = make(1.0), p2 = make(1.0);
  AdamW<double> o1({{{p1}, 0.01}}, {.lr = 0.05}), o2({{{p2}, 0.01}}, {.lr = 0.05});
  for (int k = 0; k < 3; ++k) {
    p1.GradBuffer().Fill(0.3 * (k + 1));
    o1.Step();
  }
  const std::string path = ::flowclas::testing::UniqueTempPath("adamw_state.bin");
  o1.State().Save(path);
  p2.mutable_value() = p1.value().Clone();
  o2.LoadState(Archive::Load(path));
  EXPECT_EQ(o2.step(), 3);
  for (Var<double>* p : {&p1, &p2}) p->GradBuffer().Fill(-0.7);
  o1.Step();
  o2.Step();
  // Bit equality: the state round trip restores every bit, then the same step's arithmetic.
  for (int i = 0; i < 3; ++i) EXPECT_EQ(p1.value()[i], p2.value()[i]);
}

TEST(AdamW, AParameterWithoutAGradientKeepsItsOwnStepCount) {
  // b has no gradient in the first three steps (frozen): it is not moved, and its first update
  // is a first update (t = 1), the same as a fresh optimizer's, as torch counts per parameter.
  auto make = [](const char* name) {
    return Var<double>::Parameter(Tensor<double>(Shape{2}, std::vector<double>{0.5, -1.0}), name);
  };
  Var<double> a = make("a"), b = make("b"), b_fresh = make("b");
  AdamW<double> opt({{{a, b}, 0.1}}, {.lr = 0.01});
  AdamW<double> fresh({{{b_fresh}, 0.1}}, {.lr = 0.01});
  const Tensor<double> g(Shape{2}, std::vector<double>{2.0, -0.5});
  for (int step = 0; step < 3; ++step) {
    SetGrad(a, g);
    opt.Step();
    opt.ZeroGrad();
  }
  EXPECT_EQ(b.value()[0], 0.5);
  EXPECT_EQ(opt.parameter_steps(0, 0), 3);
  EXPECT_EQ(opt.parameter_steps(0, 1), 0);
  for (int step = 0; step < 2; ++step) {
    for (const Var<double>& p : {a, b, b_fresh}) SetGrad(p, g);
    opt.Step();
    fresh.Step();
    // b's own step count makes its update the fresh optimizer's arithmetic: the same bits.
    for (int i = 0; i < 2; ++i) EXPECT_DOUBLE_EQ(b.value()[i], b_fresh.value()[i]) << step;
  }
  EXPECT_EQ(opt.step(), 5);
  EXPECT_EQ(opt.parameter_steps(0, 1), 2);
}

TEST(AdamW, PerParameterStepCountsAreSavedAndOldStatesGetTheStepCount) {
  Var<double> a = Var<double>::Parameter(Tensor<double>(Shape{2}, 1.0), "a");
  Var<double> b = Var<double>::Parameter(Tensor<double>(Shape{2}, 1.0), "b");
  AdamW<double> o1({{{a, b}, 0.0}});
  for (int k = 0; k < 3; ++k) {
    SetGrad(a, Tensor<double>(Shape{2}, 0.5));
    if (k == 2) SetGrad(b, Tensor<double>(Shape{2}, 0.5));
    o1.Step();
    o1.ZeroGrad();
  }
  AdamW<double> o2({{{a, b}, 0.0}});
  o2.LoadState(o1.State());
  EXPECT_EQ(o2.parameter_steps(0, 0), 3);
  EXPECT_EQ(o2.parameter_steps(0, 1), 1);
  // A state written before the counts existed: every parameter had every step.
  Archive old;
  const Archive s = o1.State();
  for (const std::string& name : s.Names())
    if (name != "parameter_steps") {
      if (name == "step")
        old.PutInts(name, s.GetInts(name));
      else
        old.PutTensor(name, s.GetTensor<double>(name));
    }
  AdamW<double> o3({{{a, b}, 0.0}});
  o3.LoadState(old);
  EXPECT_EQ(o3.parameter_steps(0, 1), 3);
  // Counts for another number of parameters are refused, naming the problem.
  Archive wrong = o1.State();
  wrong.PutInts("parameter_steps", {3});
  try {
    o3.LoadState(wrong);
    FAIL() << "expected ArchiveError";
  } catch (const ArchiveError& e) {
    EXPECT_NE(std::string(e.what()).find("parameter step counts"), std::string::npos) << e.what();
  }
}

TEST(AdamW, LoadStateRejectsOtherShapes) {
  Var<double> p = Var<double>::Parameter(Tensor<double>(Shape{3}), "p");
  Var<double> q = Var<double>::Parameter(Tensor<double>(Shape{4}), "q");
  AdamW<double> o1({{{p}, 0.0}}), o2({{{q}, 0.0}});
  EXPECT_THROW(o2.LoadState(o1.State()), ArchiveError);
}

}  // namespace
}  // namespace flowclas
