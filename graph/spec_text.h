#ifndef FLOWCLAS_GRAPH_SPEC_TEXT_H_
#define FLOWCLAS_GRAPH_SPEC_TEXT_H_

// The one-line specs programs take on the command line for datasets, outlier banks and encoders:
//
//   KIND[,key=value...][:PATH]        e.g. camvid,split=val,map=cityscapes:/data/camvid
//
// ParseSpec splits it: the path is everything after the first ':', so it may hold more colons.
// Encoder specs also take options after the path (dinov2:vitl14:W.pth,rein=R.pth): parsed with
// SpecPathEnd::kFirstComma, the path ends at its first ',' and key=value options follow. A key
// given twice is an error. SpecOptions hands the options out by name and refuses what is left,
// naming the options the kind takes, so a typo is never silently ignored. Errors are
// std::runtime_error quoting the whole spec.
//
//   ParsedSpec p = ParseSpec(spec);
//   SpecOptions o(p, spec);
//   const int64_t size = o.Int("size", 50);
//   o.Done();   // throws: spec "synthetic,szie=3": unknown option "szie" (synthetic takes size)

#include <cstdint>
#include <map>
#include <set>
#include <string>

namespace flowclas {

struct ParsedSpec {
  std::string kind;
  std::map<std::string, std::string> options;  // from before the path and, kFirstComma, after it
  std::string path;                            // may be empty
};

// Where a spec's path ends.
enum class SpecPathEnd {
  kSpecEnd,     // KIND[,k=v...][:PATH]             the path may hold ','
  kFirstComma,  // KIND[,k=v...][:PATH][,k=v...]    the path may not
};

// Splits a spec. Throws on an empty kind, an option without '=' and a key given twice.
ParsedSpec ParseSpec(const std::string& spec, SpecPathEnd path_end = SpecPathEnd::kSpecEnd);

// Hands a spec's options out by name; Done() refuses any left over.
class SpecOptions {
 public:
  SpecOptions(const ParsedSpec& p, const std::string& spec)
      : kind_(p.kind), left_(p.options), spec_(spec) {}
  // Each getter removes its key, notes it as one this kind takes, and returns `def` when the key
  // is absent (Int and Real also when its value is empty); Int and Real throw unless the whole
  // value is an integer / a number.
  std::string Str(const std::string& key, const std::string& def);
  int64_t Int(const std::string& key, int64_t def);
  double Real(const std::string& key, double def);
  // Whether `key` was given and not yet taken.
  bool Has(const std::string& key) const { return left_.count(key) > 0; }
  // Throws naming the first option no getter took and the options the getters asked for
  // ("... (camvid takes map, split)", or "(builtin takes no options)"): call it after every getter
  // of the kind.
  void Done() const;
  [[noreturn]] void Fail(const std::string& what) const;  // spec "<spec>": <what>

 private:
  std::string kind_;
  std::map<std::string, std::string> left_;
  std::set<std::string> asked_;
  std::string spec_;
};

}  // namespace flowclas

#endif  // FLOWCLAS_GRAPH_SPEC_TEXT_H_
