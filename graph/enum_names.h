#ifndef FLOWCLAS_GRAPH_ENUM_NAMES_H_
#define FLOWCLAS_GRAPH_ENUM_NAMES_H_

// One name table per option enum, next to the enum, read by flags and configuration files alike.
//
//   enum class SoftClampKind { kTanh, kTanhScaled };
//   template <>
//   struct EnumNames<SoftClampKind> {
//     static constexpr NamedValue<SoftClampKind> kTable[] = {{SoftClampKind::kTanh, "tanh"},
//                                                            {SoftClampKind::kTanhScaled, "tanh_scaled"}};
//   };
//
//   NameOf(SoftClampKind::kTanh)             -> "tanh"
//   ParseEnum<SoftClampKind>("tanh_scaled")  -> SoftClampKind::kTanhScaled
//   ParseEnum<SoftClampKind>("tanh2")        throws std::invalid_argument
//                                            "unknown value 'tanh2' (valid: tanh, tanh_scaled)"
//
// The first entry of a table is the enum's default where a default is needed. A table's entries
// need only `value` and `name`: a richer row works too (train/mode_spec.h keeps each objective
// mode's specification in its name table). Callers prefix the error with where the name came from
// ("--clamp_kind: ", "config.json: model.clamp_kind: ").

#include <stdexcept>
#include <string>

namespace flowclas {

template <typename E>
struct NamedValue {
  E value;
  const char* name;
};

// Specialised next to each enum with `static constexpr NamedValue<E> kTable[] = {...};`.
template <typename E>
struct EnumNames;

template <typename E>
const char* NameOf(E value) {
  for (const auto& entry : EnumNames<E>::kTable)
    if (entry.value == value) return entry.name;
  throw std::logic_error("NameOf: a value missing from its enum's name table");
}

// "a, b, c": the valid names, for messages and --help lines.
template <typename E>
std::string EnumNameList() {
  std::string names;
  for (const auto& entry : EnumNames<E>::kTable)
    names += (names.empty() ? "" : ", ") + std::string(entry.name);
  return names;
}

template <typename E>
E ParseEnum(const std::string& name) {
  for (const auto& entry : EnumNames<E>::kTable)
    if (name == entry.name) return entry.value;
  throw std::invalid_argument("unknown value '" + name + "' (valid: " + EnumNameList<E>() + ")");
}

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_ENUM_NAMES_H_
