#ifndef FLOWCLAS_APPS_ENUM_FLAG_H_
#define FLOWCLAS_APPS_ENUM_FLAG_H_

// An enum flag read through the enum's name table (graph/enum_names.h), the error naming the flag:
//
//   const ScoreFormula formula = EnumFlag<ScoreFormula>("formula", FLAGS_formula);
//   // --formula=nope throws std::invalid_argument
//   //   "--formula: unknown value 'nope' (valid: official, paper, density)"
//
// The libraries' parsers and options know no flags; the binaries add the names here.

#include <stdexcept>
#include <string>

#include "graph/enum_names.h"

namespace flowclas::apps {

template <typename E>
E EnumFlag(const char* flag, const std::string& value) {
  try {
    return ParseEnum<E>(value);
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--") + flag + ": " + e.what());
  }
}

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_ENUM_FLAG_H_
