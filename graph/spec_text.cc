#include "graph/spec_text.h"

#include <optional>
#include <stdexcept>

namespace flowclas {

namespace {

[[noreturn]] void Throw(const std::string& spec, const std::string& what) {
  throw std::runtime_error("spec \"" + spec + "\": " + what);
}

// Adds the options of "k=v,k2=v2" (a value may hold '=') to p->options.
void AddOptions(const std::string& list, const std::string& spec, ParsedSpec* p) {
  size_t at = 0;
  while (true) {
    const size_t comma = list.find(',', at);
    const std::string part =
        list.substr(at, comma == std::string::npos ? std::string::npos : comma - at);
    const size_t eq = part.find('=');
    if (eq == std::string::npos || eq == 0) Throw(spec, "option \"" + part + "\" is not key=value");
    if (!p->options.emplace(part.substr(0, eq), part.substr(eq + 1)).second)
      Throw(spec, "option \"" + part.substr(0, eq) + "\" given twice");
    if (comma == std::string::npos) return;
    at = comma + 1;
  }
}

}  // namespace

ParsedSpec ParseSpec(const std::string& spec, SpecPathEnd path_end) {
  ParsedSpec p;
  const size_t colon = spec.find(':');
  const std::string head = spec.substr(0, colon);
  const size_t comma = head.find(',');
  p.kind = head.substr(0, comma);
  if (comma != std::string::npos) AddOptions(head.substr(comma + 1), spec, &p);
  if (colon != std::string::npos) p.path = spec.substr(colon + 1);
  const size_t path_comma = p.path.find(',');
  if (path_end == SpecPathEnd::kFirstComma && path_comma != std::string::npos) {
    AddOptions(p.path.substr(path_comma + 1), spec, &p);
    p.path.resize(path_comma);
  }
  if (p.kind.empty()) Throw(spec, "no kind before ':'");
  return p;
}

std::string SpecOptions::Str(const std::string& key, const std::string& def) {
  asked_.insert(key);
  auto it = left_.find(key);
  if (it == left_.end()) return def;
  std::string v = it->second;
  left_.erase(it);
  return v;
}

namespace {

// The whole of `v` as a number by `parse` (std::stoll or std::stod); nullopt when it is not one
// or has anything after it.
template <typename T, typename Parse>
std::optional<T> WholeNumber(const std::string& v, const Parse& parse) {
  try {
    size_t used = 0;
    const T x = parse(v, &used);
    if (used == v.size()) return x;
  } catch (const std::exception&) {
  }
  return std::nullopt;
}

}  // namespace

int64_t SpecOptions::Int(const std::string& key, int64_t def) {
  const std::string v = Str(key, "");
  if (v.empty()) return def;
  const auto x = WholeNumber<int64_t>(
      v, [](const std::string& s, size_t* used) { return std::stoll(s, used); });
  if (!x) Fail("option " + key + "=" + v + " is not an integer");
  return *x;
}

double SpecOptions::Real(const std::string& key, double def) {
  const std::string v = Str(key, "");
  if (v.empty()) return def;
  const auto x =
      WholeNumber<double>(v, [](const std::string& s, size_t* used) { return std::stod(s, used); });
  if (!x) Fail("option " + key + "=" + v + " is not a number");
  return *x;
}

void SpecOptions::Done() const {
  if (left_.empty()) return;
  std::string takes;
  for (const std::string& key : asked_) takes += (takes.empty() ? "" : ", ") + key;
  Fail("unknown option \"" + left_.begin()->first + "\" (" + kind_ + " takes " +
       (takes.empty() ? "no options" : takes) + ")");
}

void SpecOptions::Fail(const std::string& what) const { Throw(spec_, what); }

}  // namespace flowclas
