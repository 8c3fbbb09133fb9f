#ifndef FLOWCLAS_GRAPH_SPEC_TEXT_H_
#define FLOWCLAS_GRAPH_SPEC_TEXT_H_

// The one-line specs programs take on the command line for datasets, outlier banks and encoders:
//
//   KIND[,key=value...][:PATH]        e.g. camvid,split=val,map=cityscapes:/data/camvid
//
// ParseSpec splits it (the path is everything after the first ':', so it may hold more colons);
// SpecOptions hands the options out by name and refuses what is left, so a typo is never silently
// ignored. Errors are std::runtime_error quoting the whole spec.
//
//   ParsedSpec p = ParseSpec(spec);
//   SpecOptions o(p, spec);
//   const int64_t size = o.Int("size", 50);
//   o.Done();   // throws: spec "synthetic,szie=3": unknown option "szie"

#include <cstdint>
#include <map>
#include <string>

namespace flowclas {

struct ParsedSpec {
  std::string kind;
  std::map<std::string, std::string> options;
  std::string path;  // may be empty
};

// Splits "kind,k=v,k2=v2:path". Throws on an empty kind or an option without '='.
ParsedSpec ParseSpec(const std::string& spec);

// Hands a spec's options out by name; Done() refuses any left over.
class SpecOptions {
 public:
  SpecOptions(const ParsedSpec& p, const std::string& spec) : left_(p.options), spec_(spec) {}
  // Each getter removes its key and returns `def` when the key is absent; Int and Real throw
  // when the value is not a whole integer / number.
  std::string Str(const std::string& key, const std::string& def);
  int64_t Int(const std::string& key, int64_t def);
  double Real(const std::string& key, double def);
  bool Has(const std::string& key) const { return left_.count(key) > 0; }
  void Done() const;  // throws naming the first option nobody asked for
  [[noreturn]] void Fail(const std::string& what) const;  // spec "<spec>": <what>

 private:
  std::map<std::string, std::string> left_;
  std::string spec_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_SPEC_TEXT_H_
