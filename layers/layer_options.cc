#include "layers/layer_options.h"

#include <charconv>
#include <cmath>
#include <cstdlib>

namespace flowclas {

std::string OptionText(bool v) { return v ? "true" : "false"; }

std::string OptionText(int64_t v) { return std::to_string(v); }

std::string OptionText(double v) {
  // The shortest text that reads back to the same double (std::to_chars without a precision).
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, r.ptr);
}

bool ParseOptionText(const std::string& text, bool* v) {
  if (text != "true" && text != "false") return false;
  *v = text == "true";
  return true;
}

bool ParseOptionText(const std::string& text, int64_t* v) {
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, *v);
  return !text.empty() && r.ec == std::errc() && r.ptr == end;
}

bool ParseOptionText(const std::string& text, double* v) {
  const char* end = text.data() + text.size();
  const auto r = std::from_chars(text.data(), end, *v);
  return !text.empty() && r.ec == std::errc() && r.ptr == end && std::isfinite(*v);
}

LayerOptionReader::LayerOptionReader(const LayerOptionList& given, std::string who)
    : given_(given), taken_(given.size(), false), who_(std::move(who)) {}

const std::string* LayerOptionReader::Take(const std::string& key) {
  for (size_t i = 0; i < given_.size(); ++i)
    if (given_[i].first == key) {
      taken_[i] = true;
      return &given_[i].second;
    }
  return nullptr;
}

void LayerOptionReader::Finish() const {
  for (size_t i = 0; i < given_.size(); ++i) {
    if (taken_[i]) continue;
    std::string names;
    for (const std::string& n : names_) names += (names.empty() ? "" : ", ") + n;
    throw FlowSpecError(who_ + ": unknown option \"" + given_[i].first + "\" (" + who_ +
                        (names.empty() ? " takes no options)" : " takes " + names + ")"));
  }
}

void LayerOptionReader::Fail(const std::string& key, const std::string& what) const {
  throw FlowSpecError(who_ + ": option " + key + ": " + what);
}

}  // namespace flowclas
