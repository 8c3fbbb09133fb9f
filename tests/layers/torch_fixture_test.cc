// One flow block and the segmentation head against PyTorch (tests/reference/make_layer_fixtures.py):
// outputs and every gradient, 1e-10 in double and float tolerance in float.
#include <gtest/gtest.h>


#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "layers/flow.h"
#include "layers/heads.h"
#include "tests/json_fixtures.h"

namespace flowclas {
namespace {

using testing::AllClose;
using testing::JsonFixture;
using testing::ShapeOf;
using testing::TensorOf;

using testing::ParamArchive;

template <typename T>
void CheckFlowBlock(double tol) {
  const nlohmann::json& fx = JsonFixture("flow_block.json");
  const int64_t c = fx["channels"];
  Flow<T> flow(FlowOptions{.channels = c, .blocks = 1});
  Archive a = ParamArchive(fx);
  a.PutInts("0.actnorm.initialised", {1});
  a.PutInts("0.permute.perm", fx["perm"].get<std::vector<int64_t>>());
  flow.Load(a);
  const Shape shape = ShapeOf(fx["shape"]);
  Var<T> x(TensorOf<T>(fx["x"], shape), true);
  const FlowResult<Var<T>> r = flow.Forward(x);
  EXPECT_TRUE(AllClose(r.y.value(), fx["y"], tol)) << "y";
  EXPECT_TRUE(AllClose(r.logdet.value(), fx["logdet"], tol)) << "logdet";
  const Var<T> g_y(TensorOf<T>(fx["g_y"], r.y.shape()));
  const Var<T> g_ld(TensorOf<T>(fx["g_logdet"], r.logdet.shape()));
  Backward(Add(Sum(Mul(r.y, g_y)), Sum(Mul(r.logdet, g_ld))));
  EXPECT_TRUE(AllClose(x.grad(), fx["grad_x"], tol)) << "grad x";
  const std::vector<std::string> names = flow.ParameterNames();
  const std::vector<Var<T>> params = flow.Parameters();
  for (size_t i = 0; i < names.size(); ++i) {
    ASSERT_TRUE(fx["grad_params"].contains(names[i])) << names[i];
    EXPECT_TRUE(AllClose(params[i].grad(), fx["grad_params"][names[i]], tol)) << names[i];
  }
}

TEST(TorchFixture, FlowBlockMatchesInDouble) { CheckFlowBlock<double>(1e-10); }
TEST(TorchFixture, FlowBlockMatchesInFloat) { CheckFlowBlock<float>(2e-5); }

template <typename T>
void CheckSegHead(double tol) {
  const nlohmann::json& fx = JsonFixture("seg_head.json");
  std::mt19937_64 rng(0);
  SegmentationHead<T> head(fx["channels"], fx["classes"], &rng);
  Archive a = ParamArchive(fx);
  const int64_t mid = fx["channels"].get<int64_t>() / 2;
  a.PutTensor("bn.running_mean", Tensor<double>(Shape{mid}, 0.0));
  a.PutTensor("bn.running_var", Tensor<double>(Shape{mid}, 1.0));
  a.PutInts("bn.num_batches_tracked", {0});
  head.Load(a);
  Var<T> z(TensorOf<T>(fx["z"], ShapeOf(fx["shape"])), true);
  const Var<T> logits = head(z);
  EXPECT_TRUE(AllClose(logits.value(), fx["logits"], tol)) << "logits";
  Backward(logits, TensorOf<T>(fx["g"], logits.shape()));
  EXPECT_TRUE(AllClose(z.grad(), fx["grad_z"], tol)) << "grad z";
  const std::vector<std::string> names = head.ParameterNames();
  const std::vector<Var<T>> params = head.Parameters();
  for (size_t i = 0; i < names.size(); ++i)
    EXPECT_TRUE(AllClose(params[i].grad(), fx["grad_params"][names[i]], tol)) << names[i];
  Archive saved;
  head.Save(&saved);
  EXPECT_TRUE(AllClose(saved.GetTensor<T>("bn.running_mean"), fx["running_mean"], tol)) << "running mean";
  EXPECT_TRUE(AllClose(saved.GetTensor<T>("bn.running_var"), fx["running_var"], tol)) << "running var";
}

TEST(TorchFixture, SegmentationHeadWithBatchNormMatchesInDouble) { CheckSegHead<double>(1e-10); }
TEST(TorchFixture, SegmentationHeadWithBatchNormMatchesInFloat) { CheckSegHead<float>(2e-5); }

}  // namespace
}  // namespace flowclas
