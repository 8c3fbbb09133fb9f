// GradientReducer (train/gradient_reducer.h) on two ranks (tests/train/on_two_ranks.h): a chain
// of small parameters trained for a few steps, the reducer's mean compared bit for bit with the
// plain one (the same backward without the hook, then one blocking sum per parameter, times 1/N).
#include "train/gradient_reducer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <string>
#include <vector>

#include "dist/process_group.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "graph/tape.h"
#include "tests/train/on_two_ranks.h"

namespace flowclas::train {
namespace {

using dist::ProcessGroup;

constexpr int kParams = 8;
constexpr int64_t kSize = 50;     // floats per parameter
constexpr int64_t kBucket = 100;  // floats per bucket: 4 buckets of 2 parameters

std::vector<Var<float>> ChainParameters() {
  std::vector<Var<float>> p;
  for (int k = 0; k < kParams; ++k) {
    Tensor<float> v(Shape{kSize});
    for (int64_t j = 0; j < kSize; ++j) v[j] = 1.0f + 0.01f * float((k * 7 + j) % 13 - 6);
    p.push_back(Var<float>::Parameter(v, "p" + std::to_string(k)));
  }
  return p;
}

// How a rank's graph uses the chain at one step.
struct Usage {
  std::vector<int> extra_first;  // also multiplied in before the chain (their last contribution)
  std::vector<int> skipped;      // left out of the chain (no gradient on this rank)
};

bool In(const std::vector<int>& v, int k) { return std::find(v.begin(), v.end(), k) != v.end(); }

// sum(((x * p_e...) * p_0 * p_1 * ... * p_7) + p_0), x a function of the rank and the step;
// halfway along, an op whose backward runs a blocking sum over the ranks (as the synchronised
// BatchNorm's does), which a rank may reach before or after it starts a bucket.
Var<float> ChainLoss(const std::vector<Var<float>>& p, int step, const Usage& usage) {
  const ProcessGroup& world = ProcessGroup::World();
  Tensor<float> x(Shape{kSize});
  for (int64_t j = 0; j < kSize; ++j)
    x[j] = 0.5f + 0.1f * float(world.rank()) + 0.01f * float((step * 3 + j) % 7);
  Var<float> h(x);
  for (int k : usage.extra_first) h = Mul(h, p[k]);
  for (int k = 0; k < kParams; ++k) {
    if (!In(usage.skipped, k)) h = Mul(h, p[k]);
    if (k == kParams / 2) {  // on every rank, whatever it skips
      Var<float> y(h.value());
      Record(y, [h, &world](const Tensor<float>& g) {
        double s = g[0];
        world.AllreduceSum(&s, 1);
        h.AccumulateGrad(g);
      });
      h = y;
    }
  }
  return Sum(Add(h, p[0]));  // p_0 again: its first contribution comes at the first entry
}

void ZeroGrads(const std::vector<Var<float>>& p) {
  for (const Var<float>& v : p) v.ZeroGrad();
}

// The mean without the reducer: a plain backward, then each parameter summed on its own.
// has[k]: whether some rank has a gradient for p_k.
std::vector<Tensor<float>> PlainMean(const std::vector<Var<float>>& p, int step, const Usage& u,
                                     std::vector<bool>* has) {
  const ProcessGroup& world = ProcessGroup::World();
  ZeroGrads(p);
  Backward(ChainLoss(p, step, u));
  std::vector<Tensor<float>> mean;
  has->clear();
  for (const Var<float>& v : p) {
    double any = v.has_grad() ? 1 : 0;
    world.AllreduceMax(&any, 1);
    has->push_back(any > 0);
    Tensor<float> g = v.has_grad() ? v.grad().Clone() : Tensor<float>(v.shape());
    world.AllreduceSum(g.data(), g.numel());
    for (int64_t j = 0; j < g.numel(); ++j) g[j] *= 1.0f / float(world.size());
    mean.push_back(g);
  }
  ZeroGrads(p);
  return mean;
}

// One step through the reducer, checked against PlainMean bit for bit.
GradientSyncTiming CheckedStep(GradientReducer* reducer, const std::vector<Var<float>>& p, int step,
                               const Usage& u) {
  std::vector<bool> has;
  const std::vector<Tensor<float>> want = PlainMean(p, step, u, &has);
  reducer->BeginBackward(p);
  Backward(ChainLoss(p, step, u), {.after_entry = [reducer] { reducer->AfterEntry(); }});
  const GradientSyncTiming t = reducer->FinishBackward();
  for (int k = 0; k < kParams; ++k) {
    EXPECT_EQ(p[k].has_grad(), has[k]) << "step " << step << " p" << k;
    if (!has[k] || !p[k].has_grad()) continue;
    // Bit equality on every CPU: the backward is the same computation with and without the hook,
    // and on two ranks each entry's sum is one addition a + b (commutative, correctly rounded)
    // whichever algorithm MPI picks for a bucket's or a parameter's size; both sides then scale
    // by 1/2, exactly. (With three or more ranks MPI's order could depend on the message size.)
    EXPECT_EQ(std::memcmp(p[k].grad().data(), want[k].data(), kSize * sizeof(float)), 0)
        << "step " << step << " p" << k << ": " << p[k].grad()[0] << " vs " << want[k][0];
  }
  ZeroGrads(p);
  return t;
}

TEST(GradientReducer, StartsBucketsDuringTheBackwardFromStepTwoAndGivesThePlainMean) {
  ON_TWO_RANKS();
  const std::vector<Var<float>> p = ChainParameters();
  GradientReducer reducer(ProcessGroup::World(), kBucket);
  for (int step = 0; step < 4; ++step) {
    const GradientSyncTiming t = CheckedStep(&reducer, p, step, {});
    EXPECT_EQ(t.buckets, 4);
    EXPECT_EQ(t.redone, 0) << "step " << step;
    // Nothing is learnt before the first backward; from the second every bucket starts from the
    // hook, the last one (p_1, p_0) after the last entry, x * p_0, has given p_0 its second part.
    EXPECT_EQ(t.started_in_backward, step == 0 ? 0 : 4) << "step " << step;
    EXPECT_GE(t.comm_seconds, 0);
  }
}

TEST(GradientReducer, AGraphThatChangesBetweenStepsAndRanksIsRedoneToTheExactMean) {
  ON_TWO_RANKS();
  const std::vector<Var<float>> p = ChainParameters();
  GradientReducer reducer(ProcessGroup::World(), kBucket);
  const int r = ProcessGroup::World().rank();
  int64_t redone = 0, early = 0;
  for (int step = 0; step < 8; ++step) {
    Usage u;
    // Odd steps: one parameter (another per rank) gets a late extra contribution, after its
    // bucket was started from last step's count; every third step one is left out.
    if (step % 2 == 1) u.extra_first = {(step + r) % kParams};
    if (step % 3 == 0) u.skipped = {(step + 2 * r + 1) % kParams};
    const GradientSyncTiming t = CheckedStep(&reducer, p, step, u);
    redone += t.redone;
    early += t.started_in_backward;
  }
  EXPECT_GT(redone, 0);
  EXPECT_GT(early, 0);
}

TEST(GradientReducer, AParameterNoRankReachesKeepsNoneOneRankReachesGetsItsShare) {
  ON_TWO_RANKS();
  const ProcessGroup& world = ProcessGroup::World();
  const Var<float> none = Var<float>::Parameter(Tensor<float>(Shape{3}, 1.0f));
  const Var<float> rank0 = Var<float>::Parameter(Tensor<float>(Shape{3}, 1.0f));
  const Var<float> both = Var<float>::Parameter(Tensor<float>(Shape{3}, 1.0f));
  const std::vector<Var<float>> params = {none, rank0, both};
  GradientReducer reducer(world, 2);  // one bucket per parameter
  for (int step = 0; step < 3; ++step) {
    // d/d rank0 = 3 on rank 0 only; d/d both = 1 + rank.
    Var<float> loss = Sum(MulScalar(both, 1.0 + world.rank()));
    if (world.rank() == 0) loss = Add(loss, Sum(MulScalar(rank0, 3.0)));
    reducer.BeginBackward(params);
    Backward(loss, {.after_entry = [&] { reducer.AfterEntry(); }});
    reducer.FinishBackward();
    EXPECT_FALSE(none.has_grad()) << "step " << step;
    ASSERT_TRUE(rank0.has_grad()) << "step " << step;
    ASSERT_TRUE(both.has_grad()) << "step " << step;
    for (int64_t j = 0; j < 3; ++j) {  // (3 + 0) / 2 and (1 + 2) / 2: exact
      EXPECT_EQ(rank0.grad()[j], 1.5f);
      EXPECT_EQ(both.grad()[j], 1.5f);
    }
    ZeroGrads(params);
  }
}

TEST(GradientReducer, RefusesAnEmptyBucket) {
  EXPECT_THROW(GradientReducer(ProcessGroup::World(), 0), std::invalid_argument);
}

}  // namespace
}  // namespace flowclas::train
