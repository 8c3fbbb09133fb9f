#ifndef FLOWCLAS_LAYERS_LAYER_OPTIONS_H_
#define FLOWCLAS_LAYERS_LAYER_OPTIONS_H_

// A flow layer's options in a flow spec (layers/flow_spec.h), from one field list per options
// struct, walked by a reader, a printer and a documenter so that the three never disagree:
//
//   struct SplineOptions { int64_t bins = 8; double bound = 3; };
//   template <typename V> void SplineFields(V& v, SplineOptions& o) {
//     v("bins", o.bins, "K, the number of bins");
//     v("bound", o.bound, "B: the spline maps [-B, B] onto itself, identity outside");
//   }
//
// Every option has a default (the struct's initial value), so a spec may leave any out; the
// canonical text prints every option, in field-list order, each value in its canonical form
// (integers in decimal, reals as the shortest text that reads back to the same double, enums by
// their name table's names, bools as true / false), so parsing the canonical text gives back the
// same options. Reading is strict: an option the list does not name, one given twice, an empty
// value or a value of the wrong form is a FlowSpecError naming the layer, the option and what is
// valid. A `Check` after the fields may refuse values out of range (FlowSpecError too).

#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "graph/enum_names.h"

namespace flowclas {

// Every error a flow spec can raise: one line naming the spec text and the token at fault. A
// runtime_error, as every reader's error about outside input is (tests/fuzz/fuzz_common.h).
class FlowSpecError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// A layer's options as text, in the order written: {{"bins", "8"}, {"bound", "3"}}.
using LayerOptionList = std::vector<std::pair<std::string, std::string>>;

// The canonical text of one option value, and its strict reading (false: not of that form).
std::string OptionText(bool v);
std::string OptionText(int64_t v);
std::string OptionText(double v);
bool ParseOptionText(const std::string& text, bool* v);
bool ParseOptionText(const std::string& text, int64_t* v);
bool ParseOptionText(const std::string& text, double* v);

// Reads the options of `given` into a struct, strictly; `who` names the layer in errors
// ("spline_coupling"). Call Finish() after the field list.
class LayerOptionReader {
 public:
  LayerOptionReader(const LayerOptionList& given, std::string who);

  template <typename V>
  void operator()(const char* key, V& value, const char* /*doc*/) {
    names_.push_back(key);
    const std::string* text = Take(key);
    if (!text) return;  // the default stays
    if constexpr (std::is_enum_v<V>) {
      try {
        value = ParseEnum<V>(*text);
      } catch (const std::invalid_argument& e) {
        Fail(key, e.what());
      }
    } else if constexpr (std::is_same_v<V, bool>) {
      if (!ParseOptionText(*text, &value)) Fail(key, "expected true or false, got '" + *text + "'");
    } else if constexpr (std::is_integral_v<V>) {
      int64_t v;
      if (!ParseOptionText(*text, &v) || v < static_cast<int64_t>(std::numeric_limits<V>::min()) ||
          v > static_cast<int64_t>(std::numeric_limits<V>::max()))
        Fail(key, "expected an integer, got '" + *text + "'");
      value = static_cast<V>(v);
    } else {
      static_assert(std::is_floating_point_v<V>, "a layer option type the reader lacks");
      double v;
      if (!ParseOptionText(*text, &v)) Fail(key, "expected a number, got '" + *text + "'");
      value = static_cast<V>(v);
    }
  }
  // Throws naming the first option no field took, and the options the layer takes.
  void Finish() const;
  // For a layer's range checks: "spline_coupling: option bins: must be >= 1, got 0".
  [[noreturn]] void Fail(const std::string& key, const std::string& what) const;

 private:
  const std::string* Take(const std::string& key);

  LayerOptionList given_;
  std::vector<bool> taken_;
  std::vector<std::string> names_;
  std::string who_;
};

// Prints every field as key=value in list order: the canonical options.
class LayerOptionWriter {
 public:
  template <typename V>
  void operator()(const char* key, V& value, const char* /*doc*/) {
    if constexpr (std::is_enum_v<V>) {
      options.emplace_back(key, NameOf(value));
    } else if constexpr (std::is_same_v<V, bool>) {
      options.emplace_back(key, OptionText(value));
    } else if constexpr (std::is_integral_v<V>) {
      options.emplace_back(key, OptionText(static_cast<int64_t>(value)));
    } else {
      options.emplace_back(key, OptionText(static_cast<double>(value)));
    }
  }
  LayerOptionList options;
};

// One line per field, for --help: "    bins=8  K, the number of bins" (enums list their names).
class LayerOptionDoc {
 public:
  template <typename V>
  void operator()(const char* key, V& value, const char* doc) {
    LayerOptionWriter w;
    w(key, value, doc);
    text += "    " + w.options[0].first + "=" + w.options[0].second + "  " + doc;
    if constexpr (std::is_enum_v<V>) text += " (" + EnumNameList<V>() + ")";
    text += "\n";
  }
  std::string text;
};

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_LAYER_OPTIONS_H_
