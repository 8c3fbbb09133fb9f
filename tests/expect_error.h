#ifndef FLOWCLAS_TESTS_EXPECT_ERROR_H_
#define FLOWCLAS_TESTS_EXPECT_ERROR_H_

// Checking an error message: f() must throw std::invalid_argument whose message contains every
// one of `parts` (the op's name and both shapes, say).
//
//   ExpectThrowsWith([&] { Concat({a, b}, 1); }, {"Concat", "[2, 3]", "[4, 3]"});

#include <gtest/gtest.h>

#include <functional>
#include <stdexcept>
#include <string>
#include <vector>

namespace flowclas::testing {

inline void ExpectThrowsWith(const std::function<void()>& f, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "expected an error";
  } catch (const std::invalid_argument& e) {
    const std::string msg = e.what();
    for (const std::string& p : parts) EXPECT_NE(msg.find(p), std::string::npos) << msg;
  }
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_EXPECT_ERROR_H_
