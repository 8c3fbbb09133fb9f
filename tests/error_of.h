#ifndef FLOWCLAS_TESTS_ERROR_OF_H_
#define FLOWCLAS_TESTS_ERROR_OF_H_

// The message of the exception `fn` throws, for tests of error texts:
//
//   EXPECT_NE(ErrorOf([&] { GroupNorm(x, w3, w3); }).find("GroupNorm:"), std::string::npos);
//
// "(no error)" when fn returns normally; an exception not derived from E propagates.

#include <exception>
#include <functional>
#include <string>

namespace flowclas::testing {

template <typename E = std::exception>
std::string ErrorOf(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const E& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace flowclas::testing

#endif  // FLOWCLAS_TESTS_ERROR_OF_H_
