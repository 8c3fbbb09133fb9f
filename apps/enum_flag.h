#ifndef FLOWCLAS_APPS_ENUM_FLAG_H_
#define FLOWCLAS_APPS_ENUM_FLAG_H_

// A flag's value parsed by a library function, the error naming the flag; an enum flag read
// through the enum's name table (graph/enum_names.h):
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

// parse(), with "--<flag>: " before the message of the std::invalid_argument it throws.
template <typename Parse>
auto ParseFlag(const char* flag, const Parse& parse) {
  try {
    return parse();
  } catch (const std::invalid_argument& e) {
    throw std::invalid_argument(std::string("--") + flag + ": " + e.what());
  }
}

template <typename E>
E EnumFlag(const char* flag, const std::string& value) {
  return ParseFlag(flag, [&] { return ParseEnum<E>(value); });
}

}  // namespace flowclas::apps

#endif  // FLOWCLAS_APPS_ENUM_FLAG_H_
