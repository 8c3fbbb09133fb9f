// The flow's invertible backward (the memory mode, layers/flow.h): the same gradients as the
// stored mode — input and every parameter, through z and the log-det — in double (to 1e-9) and
// float (to float rounding), while the tape holds a fixed handful of entries whatever L is.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/reduce.h"
#include "layers/flow.h"
#include "tests/gradcheck.h"

namespace flowclas {
namespace {

using testing::RandomNormal;

template <typename T>
std::unique_ptr<Flow<T>> RandomFlow(const std::string& spec, int blocks = 3) {
  auto flow = std::make_unique<Flow<T>>(
      FlowOptions{.channels = 6, .spec = spec, .blocks = blocks, .seed = 3});
  uint64_t seed = 10;  // random weights everywhere: no coupling is the identity
  for (const Var<T>& p : flow->Parameters())
    p.node()->value = Cast<T>(RandomNormal(p.shape(), seed++, 0.0, 0.3));
  return flow;
}

enum class Uses { kBoth, kZOnly, kLogdetOnly };

// Loss of the flow's outputs that is non-linear in z, and the gradients it leaves.
template <typename T>
struct Gradients {
  T loss;
  Tensor<T> x;
  std::vector<Tensor<T>> params;
};

template <typename T>
Gradients<T> Run(const Flow<T>& flow, const Tensor<T>& x_value, Uses uses) {
  for (const Var<T>& p : flow.Parameters()) p.ZeroGrad();
  const Var<T> x(x_value, /*requires_grad=*/true);
  const FlowResult<Var<T>> r = flow.Forward(x);
  const Var<T> w(Cast<T>(RandomNormal(r.y.shape(), 7)));
  const Var<T> v(Cast<T>(RandomNormal(r.logdet.shape(), 8)));
  const Var<T> on_z = Sum(Mul(Square(r.y), w));
  const Var<T> on_logdet = Sum(Mul(r.logdet, v));
  const Var<T> loss = uses == Uses::kBoth     ? Add(on_z, on_logdet)
                      : uses == Uses::kZOnly ? on_z
                                             : on_logdet;
  Backward(loss);
  Gradients<T> g{loss.value()[0], x.grad(), {}};
  for (const Var<T>& p : flow.Parameters()) g.params.push_back(p.grad());
  return g;
}

template <typename T>
double RelativeDiff(const Tensor<T>& a, const Tensor<T>& b) {
  EXPECT_EQ(a.shape(), b.shape());
  double diff = 0, scale = 1e-30;
  for (int64_t i = 0; i < a.numel(); ++i) {
    diff = std::max(diff, std::abs(double(a[i]) - double(b[i])));
    scale = std::max(scale, std::abs(double(a[i])));
  }
  return diff / scale;
}

// Flows of every layer type (one line each): 3 blocks of the official flow's two subnets, then
// the other layers.
const char* const kFlows[] = {
    "official",
    "official(subnet=simple)",
    "fastflow(steps=3)",
    "glow",
    "2x[actnorm, spline_coupling(bins=4, bound=2.5), permute, spline_coupling(subnet=simple)]",
};

template <typename T>
void ExpectSameGradients(const std::string& spec, Uses uses, double tolerance) {
  auto flow = RandomFlow<T>(spec);
  const Tensor<T> x = Cast<T>(RandomNormal(Shape{2, 6, 3, 5}, 1));
  const Gradients<T> stored = Run(*flow, x, uses);
  flow->set_invertible_backward(true);
  const Gradients<T> rebuilt = Run(*flow, x, uses);
  EXPECT_NEAR(rebuilt.loss, stored.loss, tolerance * std::abs(stored.loss));
  EXPECT_LT(RelativeDiff(stored.x, rebuilt.x), tolerance) << "input gradient";
  ASSERT_EQ(stored.params.size(), rebuilt.params.size());
  for (size_t i = 0; i < stored.params.size(); ++i) {
    ASSERT_TRUE(rebuilt.params[i].defined()) << flow->Parameters()[i].name();
    EXPECT_LT(RelativeDiff(stored.params[i], rebuilt.params[i]), tolerance)
        << flow->Parameters()[i].name();
  }
}

TEST(FlowMemoryMode, SameGradientsAsStoredModeDouble) {
  for (const char* spec : kFlows) {
    SCOPED_TRACE(spec);
    ExpectSameGradients<double>(spec, Uses::kBoth, 1e-9);
  }
}

TEST(FlowMemoryMode, SameGradientsAsStoredModeFloat) {
  ExpectSameGradients<float>("official", Uses::kBoth, 2e-4);
}

TEST(FlowMemoryMode, EitherOutputAloneCarriesItsGradient) {
  ExpectSameGradients<double>("official", Uses::kZOnly, 1e-9);
  ExpectSameGradients<double>("official", Uses::kLogdetOnly, 1e-9);
}

TEST(FlowMemoryMode, TapeDoesNotGrowWithTheNumberOfBlocks) {
  for (int blocks : {1, 4}) {
    auto flow = RandomFlow<float>("official", blocks);
    const Tensor<float> x = Cast<float>(RandomNormal(Shape{1, 6, 2, 2}, 1));
    Tape<float>::Current().Clear();
    flow->Forward(Var<float>(x, true));
    const size_t stored = Tape<float>::Current().size();
    Tape<float>::Current().Clear();
    flow->set_invertible_backward(true);
    flow->Forward(Var<float>(x, true));
    EXPECT_EQ(Tape<float>::Current().size(), 2u) << "the pair z, logdet (RecordPair), for any L";
    EXPECT_GT(stored, 3u * blocks);
    Tape<float>::Current().Clear();
  }
}

TEST(FlowMemoryMode, ForwardValuesAreTheStoredModes) {
  auto flow = RandomFlow<double>("official", 2);
  const Tensor<double> x = RandomNormal(Shape{2, 6, 3, 5}, 1);
  const FlowResult<Var<double>> stored = flow->Forward(Var<double>(x, true));
  flow->set_invertible_backward(true);
  const FlowResult<Var<double>> rebuilt = flow->Forward(Var<double>(x, true));
  // Equal to rounding, not bit for bit: the memory mode's forward runs the bare-tensor kernels
  // (Flow::ApplyForward on Tensor<T>), the stored mode the taped ops, which need not compute
  // their values by the same path (a pointwise op takes its value from a jet's real part, where
  // a / b is a * (1 / b); GradCheck allows a taped forward 1e-12 from its kernel). Each of the
  // about 30 ops of the two blocks is within K eps of the exact value of its sums, so two paths
  // differ by at most 2 K eps, K <= 45 terms (GroupNorm over 3 channels x 15 pixels; a 3x3
  // conv sums 27), and each coupling's exp(s), |s| <= c = 2, amplifies what comes in by at most
  // e^2: 2 * 45 * 30 * e^4 * eps, about 3e-11 of the largest magnitude.
  const double tolerance = 2 * 45 * 30 * std::exp(4.0) * std::numeric_limits<double>::epsilon();
  EXPECT_LE(RelativeDiff(stored.y.value(), rebuilt.y.value()), tolerance);
  EXPECT_LE(RelativeDiff(stored.logdet.value(), rebuilt.logdet.value()), tolerance);
  Tape<double>::Current().Clear();
}

}  // namespace
}  // namespace flowclas
