// The ranks' consistency check (train/data_parallel.h) on two ranks (tests/train/on_two_ranks.h):
// identical parameters pass; one float changed on rank 1 stops every rank with RanksDivergedError
// naming the step (flowclas_train then reports it and aborts every rank: RunOrAbort,
// tests/apps/distributed_test.cc). And the gathering of the ranks' sample names for the log.
#include "train/data_parallel.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "tests/train/on_two_ranks.h"

namespace flowclas::train {
namespace {

using dist::ProcessGroup;

std::vector<Var<float>> SameOnEveryRank() {
  return {Var<float>::Parameter(Tensor<float>(Shape{4}, 0.25f)),
          Var<float>::Parameter(Tensor<float>(Shape{2, 3}, -1.5f))};
}

TEST(RequireInSync, PassesWhenEveryRankHoldsTheSameBits) {
  ON_TWO_RANKS();
  EXPECT_NO_THROW(RequireInSync(ProcessGroup::World(), SameOnEveryRank(), 7));
}

TEST(RequireInSync, StopsEveryRankNamingTheStepWhenOneRankDiffers) {
  ON_TWO_RANKS();
  std::vector<Var<float>> params = SameOnEveryRank();
  // The smallest change there is: one bit of one float, on rank 1 only.
  if (ProcessGroup::World().rank() == 1) params[1].mutable_value()[4] = std::nextafter(-1.5f, 0.0f);
  try {
    RequireInSync(ProcessGroup::World(), params, 7);
    ADD_FAILURE() << "rank " << ProcessGroup::World().rank() << " did not see the difference";
  } catch (const RanksDivergedError& e) {
    EXPECT_NE(std::string(e.what()).find("the ranks' parameters differ after step 7"),
              std::string::npos)
        << e.what();
  }
}

TEST(GatherNames, GivesRankZeroEveryRanksNamesInRankOrder) {
  ON_TWO_RANKS();
  const ProcessGroup& world = ProcessGroup::World();
  // Rank 1 holds more names than rank 0, one of them with characters JSON escapes.
  const std::vector<std::string> mine =
      world.rank() == 0 ? std::vector<std::string>{"a+x"}
                        : std::vector<std::string>{"b+y", "c \"d\"\n+z", ""};
  const std::vector<std::string> all = GatherNames(world, mine);
  if (world.is_root())
    EXPECT_EQ(all, (std::vector<std::string>{"a+x", "b+y", "c \"d\"\n+z", ""}));
  else
    EXPECT_TRUE(all.empty());
}

TEST(ParameterChecksum, ChangesWithAnyBit) {
  std::vector<Var<float>> params = SameOnEveryRank();
  const uint64_t h = ParameterChecksum(params);
  EXPECT_EQ(ParameterChecksum(SameOnEveryRank()), h);
  params[0].mutable_value()[3] = -0.25f;  // the sign bit
  EXPECT_NE(ParameterChecksum(params), h);
}

}  // namespace
}  // namespace flowclas::train
