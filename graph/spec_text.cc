#include "graph/spec_text.h"

#include <stdexcept>

namespace flowclas {

ParsedSpec ParseSpec(const std::string& spec) {
  ParsedSpec p;
  const size_t colon = spec.find(':');
  const std::string head = spec.substr(0, colon);
  if (colon != std::string::npos) p.path = spec.substr(colon + 1);
  size_t at = 0;
  bool first = true;
  while (at <= head.size()) {
    const size_t comma = head.find(',', at);
    const std::string part =
        head.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    if (first) {
      p.kind = part;
      first = false;
    } else {
      const size_t eq = part.find('=');
      if (eq == std::string::npos || eq == 0)
        throw std::runtime_error("spec \"" + spec + "\": option \"" + part + "\" is not key=value");
      p.options[part.substr(0, eq)] = part.substr(eq + 1);
    }
    if (comma == std::string::npos) break;
    at = comma + 1;
  }
  if (p.kind.empty()) throw std::runtime_error("spec \"" + spec + "\": no kind before ':'");
  return p;
}

std::string SpecOptions::Str(const std::string& key, const std::string& def) {
  auto it = left_.find(key);
  if (it == left_.end()) return def;
  std::string v = it->second;
  left_.erase(it);
  return v;
}

int64_t SpecOptions::Int(const std::string& key, int64_t def) {
  const std::string v = Str(key, "");
  if (v.empty()) return def;
  try {
    size_t used = 0;
    const int64_t x = std::stoll(v, &used);
    if (used == v.size()) return x;
  } catch (const std::exception&) {
  }
  Fail("option " + key + "=" + v + " is not an integer");
}

double SpecOptions::Real(const std::string& key, double def) {
  const std::string v = Str(key, "");
  if (v.empty()) return def;
  try {
    size_t used = 0;
    const double x = std::stod(v, &used);
    if (used == v.size()) return x;
  } catch (const std::exception&) {
  }
  Fail("option " + key + "=" + v + " is not a number");
}

void SpecOptions::Done() const {
  if (!left_.empty()) Fail("unknown option \"" + left_.begin()->first + "\"");
}

void SpecOptions::Fail(const std::string& what) const {
  throw std::runtime_error("spec \"" + spec_ + "\": " + what);
}

}  // namespace flowclas
