// Var handles: copies share one node, and Contains asks for the node, not for an equal value.
#include "graph/variable.h"

#include <gtest/gtest.h>

#include <vector>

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

}  // namespace
}  // namespace flowclas
