// One computation, one result: the model's forward, its scores and its training gradients give
// the same bits wherever their memory lies: the heap shifted, or a fresh process whose main-thread
// stack starts elsewhere (graph/aligned_buffer.h; tests/placement.h says how). The couplings'
// soft clamp vectorises tanh and exp over a block on the stack, the convolutions hand im2col
// buffers and views to the GEMM library, and LayerNorm, the base and the heads reduce over
// channels: each of them once split its work by the address of its buffers.
#include <gtest/gtest.h>

#include "graph/ops/elementwise.h"
#include "graph/ops/pointwise.h"
#include "graph/ops/reduce.h"
#include "graph/parallel.h"
#include "graph/tape.h"
#include "layers/flowclas_model.h"
#include "tests/gradcheck.h"
#include "tests/placement.h"

namespace flowclas {
namespace {

TEST(Placement, ModelForwardScoresAndGradientsDoNotDependOnWhereTheirMemoryLies) {
  FlowClasModel<float> model(
      {.flow = {.channels = 32, .blocks = 2}, .projection_channels = 8, .num_classes = 3});
  const Tensor<float> f = Cast<float>(testing::RandomNormal(Shape{2, 32, 9, 13}, 3, 0.5, 2.0));
  model.InitializeFromData(f);
  // Off the identity start, so that the couplings' tanh and exp see values other than 0.
  testing::PerturbParameters(model.Parameters(), 40, 0.2);
  // One thread: every block then runs on the main thread, whose stack moves with the environment
  // (a pool thread's stack is a fresh mapping at the same offset in every run).
  const int saved = NumThreads();
  SetNumThreads(1);
  testing::ExpectPlacementIndependent([&] {
    std::string bytes = testing::BytesOf(model.AnomalyScore(f, 36, 52, ScoreFormula::kDensity));
    for (Var<float> p : model.Parameters()) p.ZeroGrad();
    const ModelOutput<Var<float>> out = model.Forward(Var<float>(f));
    const Var<float> seg = model.Segment(out.z), proj = model.Project(out.z);
    Backward(Sum(Add(Add(Sum(out.log_pz), Sum(out.logdet)), Add(Sum(Square(seg)), Sum(proj)))));
    for (const Var<float>& p : model.Parameters())
      if (p.has_grad()) bytes += testing::BytesOf(p.grad());
    return bytes;
  });
  SetNumThreads(saved);
}

}  // namespace
}  // namespace flowclas
