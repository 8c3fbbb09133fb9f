// Var handles: copies share one node, Contains asks for the node, not for an equal value, and a
// frozen leaf is a constant to the ops recorded meanwhile.
#include "graph/variable.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <vector>

#include "graph/ops/elementwise.h"
#include "graph/ops/reduce.h"
#include "graph/tape.h"

namespace flowclas {
namespace {

TEST(Variable, ACopyIsTheSameNode) {
  const Var<float> a = Var<float>::Parameter(Tensor<float>(Shape{2}, 1.0f), "a");
  const Var<float> handle = a;
  handle.GradBuffer()[0] = 3.0f;  // through the copy
  EXPECT_EQ(handle.node(), a.node());
  EXPECT_EQ(a.grad()[0], 3.0f);
}

TEST(Variable, ContainsComparesNodesNotValues) {
  const Var<float> a = Var<float>::Parameter(Tensor<float>(Shape{2}, 1.0f));
  const Var<float> twin = Var<float>::Parameter(Tensor<float>(Shape{2}, 1.0f));
  const std::vector<Var<float>> vars = {a};
  EXPECT_TRUE(Contains(vars, Var<float>(a)));
  EXPECT_FALSE(Contains(vars, twin));  // an equal value in another node
  EXPECT_FALSE(Contains(std::vector<Var<float>>{}, a));
}

TEST(Variable, AFrozenLeafGetsNoGradientAndThawsAgain) {
  const Var<double> a = Var<double>::Parameter(Tensor<double>(Shape{2}, 2.0), "a");
  const Var<double> b = Var<double>::Parameter(Tensor<double>(Shape{2}, 3.0), "b");
  a.set_requires_grad(false);
  Backward(Sum(Mul(a, b)));  // gradients 3 and 2: exact
  EXPECT_FALSE(a.has_grad());
  ASSERT_TRUE(b.has_grad());
  EXPECT_EQ(b.grad()[0], 2.0);
  a.set_requires_grad(true);
  b.ZeroGrad();
  Backward(Sum(Mul(a, b)));
  ASSERT_TRUE(a.has_grad());
  EXPECT_EQ(a.grad()[0], 3.0);
  EXPECT_THROW(Mul(a, b).set_requires_grad(false), std::logic_error);  // not a leaf
}

}  // namespace
}  // namespace flowclas
