#ifndef FLOWCLAS_TESTS_EVAL_EVAL_TEST_UTIL_H_
#define FLOWCLAS_TESTS_EVAL_EVAL_TEST_UTIL_H_

// Small helpers shared by the eval tests: a committed JSON fixture and a fresh temp dir.

#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "tests/json_fixtures.h"
#include "tests/temp_path.h"

namespace flowclas::eval::testing {

// An empty directory under the GoogleTest temp dir, unique to the running test and process
// (tests/temp_path.h says why the process id).
inline std::string FreshDir(const std::string& tag) {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::filesystem::path dir = ::flowclas::testing::UniqueTempPath(
      "flowclas_eval_" + tag + "_" + info->test_suite_name() + "_" + info->name());
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  return dir.string();
}

}  // namespace flowclas::eval::testing

#endif  // FLOWCLAS_TESTS_EVAL_EVAL_TEST_UTIL_H_
