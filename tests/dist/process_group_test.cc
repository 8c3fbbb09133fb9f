// dist::ProcessGroup without a launcher: a group of one whose collectives leave the data as it is
// (a sum over one rank), and whose RunOrAbort rethrows, so the binaries report errors as before.
#include "dist/process_group.h"

#include <gtest/gtest.h>

#include <stdexcept>
#include <string>
#include <vector>

namespace flowclas::dist {
namespace {

TEST(ProcessGroup, WithoutALauncherIsAGroupOfOne) {
  ASSERT_FALSE(LaunchedByMpi()) << "run this test without mpirun";
  const ProcessGroup& world = ProcessGroup::World();
  EXPECT_EQ(world.rank(), 0);
  EXPECT_EQ(world.size(), 1);
  EXPECT_TRUE(world.is_root());
  EXPECT_EQ(&world, &ProcessGroup::World());
}

TEST(ProcessGroup, CollectivesOfOneRankKeepTheData) {
  const ProcessGroup& world = ProcessGroup::World();
  std::vector<float> f = {1.5f, -2};
  std::vector<double> d = {3, 4};
  world.AllreduceSum(f.data(), 2);
  world.AllreduceSum(d.data(), 2);
  world.AllreduceMin(d.data(), 2);
  world.AllreduceMax(d.data(), 2);
  world.StartAllreduceSum(f.data(), 2).Wait();
  EXPECT_TRUE(world.StartAllreduceSum(f.data(), 2).Test());
  EXPECT_EQ(f, (std::vector<float>{1.5f, -2}));
  EXPECT_EQ(d, (std::vector<double>{3, 4}));
  std::string s = "run_dir";
  world.Broadcast(&s);
  EXPECT_EQ(s, "run_dir");
  std::vector<float> all(2);
  world.Allgather(f.data(), 2, all.data());
  EXPECT_EQ(all, f);
  EXPECT_EQ(world.GatherToRoot("frame"), std::vector<std::string>{"frame"});
  world.Barrier();
}

TEST(ProcessGroup, RunOrAbortOfOneRankRethrows) {
  const ProcessGroup& world = ProcessGroup::World();
  EXPECT_EQ(world.RunOrAbort("test", [] { return 7; }), 7);
  EXPECT_THROW(world.RunOrAbort("test", []() -> int { throw std::runtime_error("bad file"); }),
               std::runtime_error);
}

}  // namespace
}  // namespace flowclas::dist
