#ifndef FLOWCLAS_TESTS_TRAIN_ON_TWO_RANKS_H_
#define FLOWCLAS_TESTS_TRAIN_ON_TWO_RANKS_H_

// A GoogleTest test that runs on two MPI ranks. ctest starts the test binary as one process
// (dist::ProcessGroup::World() is a group of one); ON_TWO_RANKS() then runs the same test again
// under `mpirun -np 2` and passes when both ranks pass it (skipped, with the reason, without MPI
// or mpirun); on the ranks it lets the body run.
//
//   TEST(Unit, WhatItChecks) {
//     ON_TWO_RANKS();
//     ... the body, on rank 0 and rank 1 (collectives are real) ...
//   }
//
// A rank that fails stops at its next collective while the other waits there: `timeout` ends
// such a hang as a failure.

#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <string>

#include "dist/process_group.h"
#include "tests/apps/train_child.h"

namespace flowclas::testing {

inline void RunOnTwoRanks() {
  if (!dist::ProcessGroup::BuiltWithMpi())
    GTEST_SKIP() << "built without MPI (install libopenmpi-dev and configure again)";
  if (std::system("command -v mpirun > /dev/null 2>&1") != 0)
    GTEST_SKIP() << "mpirun is not on the PATH (install openmpi-bin)";
  char exe[4096];
  const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1);
  ASSERT_GT(n, 0);
  exe[n] = 0;
  const ::testing::TestInfo* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const CommandResult r = RunCommand("timeout 120 " + Mpirun(2) + " " + exe +
                                     " --gtest_color=no --gtest_filter=" + info->test_suite_name() +
                                     "." + info->name());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  size_t passed = 0;
  for (size_t at = 0; (at = r.output.find("[  PASSED  ] 1 test", at)) != std::string::npos; ++at)
    ++passed;
  EXPECT_EQ(passed, 2u) << "both ranks must pass:\n" << r.output;
}

}  // namespace flowclas::testing

#define ON_TWO_RANKS()                                       \
  if (::flowclas::dist::ProcessGroup::World().size() == 1) { \
    ::flowclas::testing::RunOnTwoRanks();                    \
    return;                                                  \
  }                                                          \
  ASSERT_EQ(::flowclas::dist::ProcessGroup::World().size(), 2)

#endif  // FLOWCLAS_TESTS_TRAIN_ON_TWO_RANKS_H_
