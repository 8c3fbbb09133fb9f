#ifndef FLOWCLAS_TESTS_TEST_DATA_H_
#define FLOWCLAS_TESTS_TEST_DATA_H_

// Locating the real data beside the project (../shared/data) from a test.
//
//   TEST(CityscapesReader, ReadsRealFrames) {
//     REQUIRE_SHARED_DATA(dir, "cityscapes");  // GTEST_SKIPs with a message when absent
//     ... use dir ...
//   }
//
// The root comes from $FLOWCLAS_SHARED_DIR (set by ctest to <source>/../shared), falling back to
// ../shared relative to the working directory.

#include <gtest/gtest.h>

#include <string>

namespace flowclas::testing {

// "<shared>/data/<sub>" when it exists, "" otherwise.
std::string SharedDataDir(const std::string& sub);

// The directory of the project's committed golden fixtures (tests/reference/fixtures).
std::string FixtureDir();

}  // namespace flowclas::testing

// Declares `const std::string var` = ../shared/data/<sub>, or skips the current test with a message
// naming the missing folder when it is absent.
#define REQUIRE_SHARED_DATA(var, sub)                                                        \
  const std::string var = ::flowclas::testing::SharedDataDir(sub);                          \
  if (var.empty())                                                                          \
  GTEST_SKIP() << "needs ../shared/data/" << (sub)                                          \
               << " (real data beside the project); it is absent here, so this test is skipped"

#endif  // FLOWCLAS_TESTS_TEST_DATA_H_
