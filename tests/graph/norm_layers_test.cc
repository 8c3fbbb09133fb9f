// LayerNorm over channels, GroupNorm and BatchNorm: gradchecks (BatchNorm through its batch
// statistics and with frozen running averages), float vs double, values against loops written
// from the definitions, PyTorch's running-average rule, and shape errors.
#include "graph/ops/norm_layers.h"

#include <gtest/gtest.h>

#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <string>
#include <type_traits>
#include <vector>

#include "graph/ops/channels.h"
#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/reduce.h"
#include "tests/error_of.h"
#include "tests/gradcheck.h"
#include "tests/graph/thread_count.h"

namespace flowclas {
namespace {

using testing::FloatMatchesDouble;
using testing::GradCheck;
using testing::RandomNormal;
using testing::RandomUniform;

// The scalar of a gradcheck argument (Var<T> or Tensor<S>).
template <typename X>
struct ScalarOfArg;
template <typename S>
struct ScalarOfArg<Tensor<S>> {
  using type = S;
};
template <typename T>
struct ScalarOfArg<Var<T>> {
  using type = T;
};
template <typename X>
using ArgScalar = typename ScalarOfArg<std::decay_t<X>>::type;

// The affine parameters used throughout: weight around 1, bias around 0, never exactly trivial.
Tensor<double> Weight(int64_t c, uint64_t seed) { return RandomUniform(Shape{c}, seed, 0.5, 1.5); }
Tensor<double> Bias(int64_t c, uint64_t seed) { return RandomNormal(Shape{c}, seed, 0, 0.5); }

// y = (x - mu) / sqrt(var + eps) * w[c] + b[c] for one set of entries (indices into x).
void NormaliseSet(const Tensor<double>& x, const std::vector<int64_t>& set,
                  const std::vector<int64_t>& channel, const Tensor<double>& w,
                  const Tensor<double>& b, double eps, Tensor<double>* y) {
  double mu = 0, var = 0;
  for (int64_t j : set) mu += x[j];
  mu /= static_cast<double>(set.size());
  for (int64_t j : set) var += (x[j] - mu) * (x[j] - mu);
  var /= static_cast<double>(set.size());
  for (size_t t = 0; t < set.size(); ++t) {
    const int64_t j = set[t], c = channel[t];
    (*y)[j] = (x[j] - mu) / std::sqrt(var + eps) * w[c] + b[c];
  }
}

void ExpectNear(const Tensor<double>& a, const Tensor<double>& b, double tol) {
  ASSERT_EQ(a.shape(), b.shape());
  for (int64_t i = 0; i < a.numel(); ++i) EXPECT_NEAR(a[i], b[i], tol) << "at " << i;
}

// ---------------------------------------------------------------------------------------------
// ChannelLayerNorm

TEST(ChannelLayerNorm, PassesGradcheckOnImagesAndRows) {
  auto f = [](const auto& in) { return ChannelLayerNorm(in[0], in[1], in[2]); };
  const std::vector<Tensor<double>> image{RandomNormal(Shape{2, 3, 2, 2}, 1, 0.5, 2), Weight(3, 2),
                                          Bias(3, 3)};
  const std::vector<Tensor<double>> rows{RandomNormal(Shape{4, 5}, 4), Weight(5, 5), Bias(5, 6)};
  EXPECT_TRUE(GradCheck(f, image));
  EXPECT_TRUE(GradCheck(f, rows));
  EXPECT_TRUE(FloatMatchesDouble(f, image));
  EXPECT_TRUE(FloatMatchesDouble(f, rows));
}

TEST(ChannelLayerNorm, NormalisesEachPixelOverChannels) {
  const Tensor<double> x = RandomNormal(Shape{2, 4, 3, 2}, 7, 3, 2), w = Weight(4, 8),
                       b = Bias(4, 9);
  Tensor<double> expected(x.shape());
  for (int n = 0; n < 2; ++n)
    for (int p = 0; p < 6; ++p) {
      std::vector<int64_t> set, channel;
      for (int c = 0; c < 4; ++c) {
        set.push_back((n * 4 + c) * 6 + p);
        channel.push_back(c);
      }
      NormaliseSet(x, set, channel, w, b, 1e-5, &expected);
    }
  ExpectNear(ChannelLayerNorm(x, w, b), expected, 1e-13);
}

// ---------------------------------------------------------------------------------------------
// GroupNorm

TEST(GroupNorm, PassesGradcheckWithOneAndTwoGroups) {
  const std::vector<Tensor<double>> in{RandomNormal(Shape{2, 4, 2, 2}, 10, -0.5, 1.5),
                                       Weight(4, 11), Bias(4, 12)};
  for (int groups : {1, 2}) {
    auto f = [groups](const auto& in) { return GroupNorm(in[0], in[1], in[2], groups); };
    EXPECT_TRUE(GradCheck(f, in)) << groups << " groups";
    EXPECT_TRUE(FloatMatchesDouble(f, in)) << groups << " groups";
  }
}

TEST(GroupNormRelu, PassesGradcheckAndEqualsReluOfGroupNorm) {
  // Random inputs: no normalised value of these seeds lies within the finite-difference step of
  // ReLU's kink at 0.
  const std::vector<Tensor<double>> in{RandomNormal(Shape{2, 4, 3, 3}, 21, -0.5, 1.5),
                                       Weight(4, 22), Bias(4, 23)};
  for (int groups : {1, 2}) {
    auto f = [groups](const auto& v) { return GroupNormRelu(v[0], v[1], v[2], groups); };
    EXPECT_TRUE(GradCheck(f, in)) << groups << " groups";
    EXPECT_TRUE(FloatMatchesDouble(f, in)) << groups << " groups";
    const Tensor<double> fused = f(in), composed = Relu(GroupNorm(in[0], in[1], in[2], groups));
    int zeros = 0;
    // Bit equality holds on every CPU (and no GEMM is involved): both are ApplyNorm's one loop
    // (graph/ops/norm_layers.cc), the fused one its kRelu instantiation, which computes the same
    // statistics and the same per-entry expression and only then selects 0 or the value, as Relu.
    for (int64_t i = 0; i < fused.numel(); ++i) {
      EXPECT_EQ(fused[i], composed[i]) << i;
      zeros += fused[i] == 0;
    }
    EXPECT_GT(zeros, 10) << "the ReLU must cut somewhere for the check to mean anything";
  }
  // The taped gradients equal those of the two separate ops.
  auto grads = [&](bool fused) {
    std::vector<Var<double>> v;
    for (const auto& t : in) v.emplace_back(t.Clone(), true);
    const Var<double> y =
        fused ? GroupNormRelu(v[0], v[1], v[2]) : Relu(GroupNorm(v[0], v[1], v[2]));
    Backward(Sum(Square(y)));
    return std::vector<Tensor<double>>{v[0].grad(), v[1].grad(), v[2].grad()};
  };
  const auto a = grads(true), b = grads(false);
  for (int k = 0; k < 3; ++k) ExpectNear(a[k], b[k], 1e-12);
}

TEST(GroupNorm, NormalisesEachSampleOverItsGroup) {
  const Tensor<double> x = RandomNormal(Shape{2, 6, 2, 3}, 13, 1, 3), w = Weight(6, 14),
                       b = Bias(6, 15);
  for (int groups : {1, 3}) {
    const int cg = 6 / groups;
    Tensor<double> expected(x.shape());
    for (int n = 0; n < 2; ++n)
      for (int g = 0; g < groups; ++g) {
        std::vector<int64_t> set, channel;
        for (int c = g * cg; c < (g + 1) * cg; ++c)
          for (int p = 0; p < 6; ++p) {
            set.push_back((n * 6 + c) * 6 + p);
            channel.push_back(c);
          }
        NormaliseSet(x, set, channel, w, b, 1e-5, &expected);
      }
    ExpectNear(GroupNorm(x, w, b, groups), expected, 1e-13);
  }
}

// ---------------------------------------------------------------------------------------------
// BatchNorm

// One state per real type, so one generic gradcheck lambda can pick the one its scalar needs.
struct BothStates {
  BatchNormState<float> f;
  BatchNormState<double> d;
  template <typename R>
  BatchNormState<R>* Get() {
    if constexpr (std::is_same_v<R, float>) {
      return &f;
    } else {
      return &d;
    }
  }
};

TEST(BatchNorm, TrainingModePassesGradcheckThroughBatchStatistics) {
  const std::vector<Tensor<double>> in{RandomNormal(Shape{3, 2, 2, 2}, 16, 0.5, 2), Weight(2, 17),
                                       Bias(2, 18)};
  BothStates states{BatchNormState<float>(2), BatchNormState<double>(2)};
  auto f = [&](const auto& in) {
    using R = RealScalar<ArgScalar<decltype(in[0])>>;
    return BatchNorm(in[0], in[1], in[2], states.Get<R>(), BatchNormOptions{});
  };
  EXPECT_TRUE(GradCheck(f, in));
  EXPECT_TRUE(FloatMatchesDouble(f, in));
  // Also N x C input (BatchNorm1d), and no running statistics at all.
  const std::vector<Tensor<double>> rows{RandomNormal(Shape{5, 3}, 19), Weight(3, 20), Bias(3, 21)};
  auto untracked = [](const auto& in) { return BatchNorm(in[0], in[1], in[2], nullptr); };
  EXPECT_TRUE(GradCheck(untracked, rows));
  EXPECT_TRUE(FloatMatchesDouble(untracked, rows));
}

// The sum over two "processes" that are two threads of this test: each call waits for the other
// thread's call and both get the sum (what MPI_Allreduce does for two ranks).
class TwoThreadSum {
 public:
  void Sum(double* data, int64_t n) {
    std::unique_lock<std::mutex> lock(mutex_);
    const int64_t generation = generation_;
    if (arrived_ == 0) {
      partial_.assign(data, data + n);
    } else {
      for (int64_t i = 0; i < n; ++i) partial_[i] += data[i];
    }
    if (++arrived_ == 2) {
      result_ = partial_;
      arrived_ = 0;
      ++generation_;
      changed_.notify_all();
    } else {
      changed_.wait(lock, [&] { return generation_ != generation; });
    }
    std::copy(result_.begin(), result_.end(), data);
  }

 private:
  std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<double> partial_, result_;
  int arrived_ = 0;
  int64_t generation_ = 0;
};

TEST(BatchNorm, SynchronisedOverTwoProcessesEqualsTheWholeBatch) {
  // A loss sum(y * r) over a batch of 4; "processes" 0 and 1 (threads, each with its own tape)
  // hold images 0-1 and 2-3. Their y, g_x and running statistics must be the whole batch's, and
  // their g_weight, g_bias must add up to it.
  const Tensor<double> x = RandomNormal(Shape{4, 3, 2, 3}, 40, 0.5, 2), r = RandomNormal(x.shape(), 41);
  const Tensor<double> w = Weight(3, 42), b = Bias(3, 43);
  struct Out {
    Tensor<double> y, g_x, g_w, g_b;
    BatchNormState<double> state{3};
  };
  auto run = [&](int64_t begin, int64_t end, const CrossProcessSum* sync, Out* out) {
    const Var<double> xv = Var<double>::Parameter(SliceBatch(x, begin, end));
    const Var<double> wv = Var<double>::Parameter(w), bv = Var<double>::Parameter(b);
    BatchNormOptions options;
    options.sync = sync;
    const Var<double> y = BatchNorm(xv, wv, bv, &out->state, options);
    Backward(Sum(Mul(y, Var<double>(SliceBatch(r, begin, end)))));
    out->y = y.value();
    out->g_x = xv.grad();
    out->g_w = wv.grad();
    out->g_b = bv.grad();
  };
  Out whole, part[2];
  run(0, 4, nullptr, &whole);
  TwoThreadSum two;
  const CrossProcessSum sum = [&two](double* data, int64_t n) { two.Sum(data, n); };
  std::thread other([&] { run(2, 4, &sum, &part[1]); });
  run(0, 2, &sum, &part[0]);
  other.join();
  auto expect_near = [](const Tensor<double>& a, const Tensor<double>& b, const char* what) {
    ASSERT_EQ(a.shape(), b.shape()) << what;
    for (int64_t i = 0; i < a.numel(); ++i) EXPECT_NEAR(a[i], b[i], 1e-12) << what << " " << i;
  };
  expect_near(ConcatBatch(std::vector<Tensor<double>>{part[0].y, part[1].y}), whole.y, "y");
  expect_near(ConcatBatch(std::vector<Tensor<double>>{part[0].g_x, part[1].g_x}), whole.g_x, "g_x");
  expect_near(Add(part[0].g_w, part[1].g_w), whole.g_w, "g_weight");
  expect_near(Add(part[0].g_b, part[1].g_b), whole.g_b, "g_bias");
  for (const Out& p : part) {
    expect_near(p.state.running_mean, whole.state.running_mean, "running_mean");
    expect_near(p.state.running_var, whole.state.running_var, "running_var");
  }
}

TEST(BatchNorm, InferenceModePassesGradcheckWithFrozenStatistics) {
  const std::vector<Tensor<double>> in{RandomNormal(Shape{2, 3, 2, 2}, 22), Weight(3, 23),
                                       Bias(3, 24)};
  BothStates states;
  states.d.running_mean = RandomNormal(Shape{3}, 25);
  states.d.running_var = RandomUniform(Shape{3}, 26, 0.5, 2.0);
  states.f.running_mean = Cast<float>(states.d.running_mean);
  states.f.running_var = Cast<float>(states.d.running_var);
  BatchNormOptions inference;
  inference.training = false;
  auto f = [&](const auto& in) {
    using R = RealScalar<ArgScalar<decltype(in[0])>>;
    return BatchNorm(in[0], in[1], in[2], states.Get<R>(), inference);
  };
  EXPECT_TRUE(GradCheck(f, in));
  EXPECT_TRUE(FloatMatchesDouble(f, in));
  // Inference neither reads the batch statistics nor touches the state.
  const Tensor<double> y = BatchNorm(in[0], in[1], in[2], &states.d, inference);
  for (int n = 0; n < 2; ++n)
    for (int c = 0; c < 3; ++c)
      for (int p = 0; p < 4; ++p) {
        const int64_t j = (n * 3 + c) * 4 + p;
        const double expected = (in[0][j] - states.d.running_mean[c]) /
                                    std::sqrt(states.d.running_var[c] + 1e-5) * in[1][c] +
                                in[2][c];
        EXPECT_NEAR(y[j], expected, 1e-13);
      }
  EXPECT_EQ(states.d.num_batches_tracked, 0);
}

TEST(BatchNorm, TrainingNormalisesOverTheBatchAndUpdatesRunningStatsLikeTorch) {
  const Tensor<double> x = RandomNormal(Shape{2, 3, 2, 2}, 27, 1, 2), w = Weight(3, 28),
                       b = Bias(3, 29);
  BatchNormState<double> state(3);
  BatchNormOptions options;
  options.momentum = 0.25;
  const Tensor<double> y1 = BatchNorm(x, w, b, &state, options);
  const Tensor<double> x2 = RandomNormal(x.shape(), 30, -1, 0.5);
  BatchNorm(x2, w, b, &state, options);
  EXPECT_EQ(state.num_batches_tracked, 2);

  Tensor<double> expected(x.shape());
  for (int c = 0; c < 3; ++c) {
    std::vector<int64_t> set, channel;
    for (int n = 0; n < 2; ++n)
      for (int p = 0; p < 4; ++p) {
        set.push_back((n * 3 + c) * 4 + p);
        channel.push_back(c);
      }
    NormaliseSet(x, set, channel, w, b, 1e-5, &expected);
    // The running averages start at (0, 1) and take momentum of each batch's mean and of its
    // unbiased variance (divisor M - 1 = 7).
    double rm = 0, rv = 1;
    for (const Tensor<double>* batch : {&x, &x2}) {
      double mu = 0, ss = 0;
      for (int64_t j : set) mu += (*batch)[j];
      mu /= 8;
      for (int64_t j : set) ss += ((*batch)[j] - mu) * ((*batch)[j] - mu);
      rm = 0.75 * rm + 0.25 * mu;
      rv = 0.75 * rv + 0.25 * ss / 7;
    }
    EXPECT_NEAR(state.running_mean[c], rm, 1e-14);
    EXPECT_NEAR(state.running_var[c], rv, 1e-14);
  }
  ExpectNear(y1, expected, 1e-13);
}

TEST(BatchNorm, TapedFloatOpUpdatesTheStateOncePerCall) {
  Var<float> x(Cast<float>(RandomNormal(Shape{4, 2, 3, 3}, 31, 2, 3)), true);
  Var<float> w = Var<float>::Parameter(Tensor<float>(Shape{2}, 1.f));
  Var<float> b = Var<float>::Parameter(Tensor<float>(Shape{2}, 0.f));
  BatchNormState<float> state(2);
  BatchNormState<double> reference(2);
  const Var<float> y = BatchNorm(x, w, b, &state);
  BatchNorm(Cast<double>(x.value()), Cast<double>(w.value()), Cast<double>(b.value()), &reference);
  EXPECT_EQ(state.num_batches_tracked, 1);
  for (int c = 0; c < 2; ++c) {
    EXPECT_NEAR(state.running_mean[c], reference.running_mean[c], 1e-6);
    EXPECT_NEAR(state.running_var[c], reference.running_var[c], 1e-5);
  }
  Tape<float>::Current().Clear();
}

// ---------------------------------------------------------------------------------------------
// Errors

std::string ErrorOf(const std::function<void()>& fn) {
  return testing::ErrorOf<std::invalid_argument>(fn);
}

TEST(NormLayers, ShapeErrorsNameTheOpAndBothShapes) {
  Var<float> x(Tensor<float>(Shape{2, 4, 3, 3}));
  Var<float> w4(Tensor<float>(Shape{4})), w3(Tensor<float>(Shape{3}));
  for (const std::string op : {"ChannelLayerNorm", "GroupNorm", "BatchNorm"}) {
    const std::string msg = ErrorOf([&] {
      if (op == "ChannelLayerNorm") ChannelLayerNorm(x, w3, w4);
      if (op == "GroupNorm") GroupNorm(x, w3, w4);
      if (op == "BatchNorm") BatchNorm(x, w3, w4, nullptr);
    });
    EXPECT_NE(msg.find(op + ": weight must be [C]"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[3]"), std::string::npos) << msg;
    EXPECT_NE(msg.find("[2, 4, 3, 3]"), std::string::npos) << msg;
  }
  std::string msg = ErrorOf([&] { GroupNorm(x, w4, w4, 3); });
  EXPECT_NE(msg.find("GroupNorm: 3 groups do not divide"), std::string::npos) << msg;
  BatchNormOptions inference;
  inference.training = false;
  msg = ErrorOf([&] { BatchNorm(x, w4, w4, nullptr, inference); });
  EXPECT_NE(msg.find("BatchNorm: inference mode needs"), std::string::npos) << msg;
  Var<float> single(Tensor<float>(Shape{1, 4}));
  msg = ErrorOf([&] { BatchNorm(single, w4, w4, nullptr); });
  EXPECT_NE(msg.find("more than one value per channel"), std::string::npos) << msg;
  BatchNormState<float> wrong(3);
  msg = ErrorOf([&] { BatchNorm(x, w4, w4, &wrong); });
  EXPECT_NE(msg.find("running statistics must be [C]"), std::string::npos) << msg;
}

TEST(NormLayers, SameResultForAnyThreadCount) {
  // Per-pixel statistics (LayerNorm), per-sample (GroupNorm) and per-channel (BatchNorm) sums.
  const Shape big = testing::LargeShape();
  const int64_t c = big[1];
  const std::vector<Tensor<double>> args{RandomNormal(big, 8), Weight(c, 9), Bias(c, 10)};
  testing::ExpectSameForAnyThreadCount([&] {
    std::vector<Tensor<float>> r;
    BatchNormState<float> state(c);
    for (const auto& op : std::vector<std::function<Var<float>(const std::vector<Var<float>>&)>>{
             [](const std::vector<Var<float>>& in) {
               return ChannelLayerNorm(in[0], in[1], in[2]);
             },
             [](const std::vector<Var<float>>& in) { return GroupNorm(in[0], in[1], in[2], 4); },
             [](const std::vector<Var<float>>& in) {
               return GroupNormRelu(in[0], in[1], in[2], 1);
             },
             [&](const std::vector<Var<float>>& in) {
               return BatchNorm(in[0], in[1], in[2], &state);
             }})
      for (const Tensor<float>& t : testing::ValueAndGrads(args, op)) r.push_back(t);
    r.push_back(state.running_mean);
    r.push_back(state.running_var);
    return r;
  });
}

}  // namespace
}  // namespace flowclas
