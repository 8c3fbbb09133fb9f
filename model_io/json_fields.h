#ifndef FLOWCLAS_MODEL_IO_JSON_FIELDS_H_
#define FLOWCLAS_MODEL_IO_JSON_FIELDS_H_

// Strict JSON for plain settings structs, from one field list per struct. The list is a function
// template walked by a writer and by a reader, so the two can never disagree:
//
//   template <typename V> void PointFields(V& v, Point& p) { v("x", p.x); v("y", p.y); }
//   nlohmann::json j = WriteStruct(point, [](auto& v, Point& p) { PointFields(v, p); });
//   Point q = ReadStruct<Point>(j, "point.json", [](auto& v, Point& p) { PointFields(v, p); });
//
// Reading refuses a missing key, a key the list does not name, a value of the wrong type (or an
// integer out of its field's range) and an enum name outside the enum's name table
// (graph/enum_names.h), with a ConfigError naming the source and the key's path:
//   "runs/a/config.json: model.clamp_kind: unknown value 'tanh2' (valid: tanh, tanh_scaled)"
// v.Object(key, fields) nests a struct; v.Added(key, value, before) is a field added after files
// were first written: the writer leaves it out while it holds `before` (so older files keep their
// bytes) and the reader takes `before` when it is absent (so older files still load).
//
// Field types: bool, integers, floating point, std::string, std::vector<double>, enums with a name
// table. The train/ run configuration and the model architecture of model_io/architecture.h use it.

#include <algorithm>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "graph/enum_names.h"

namespace flowclas::model_io {

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Walks one struct's fields into a JSON object. V& because the reader below walks the same
// field lists with non-const references.
class JsonFieldWriter {
 public:
  template <typename V>
  void operator()(const char* key, V& value) {
    if constexpr (std::is_enum_v<V>) {
      json_[key] = NameOf(value);
    } else {
      json_[key] = value;
    }
  }
  // A field added after configurations were first written: left out while it holds the value
  // every older run had, so those records (and the checkpoints holding them) keep their bytes.
  template <typename V>
  void Added(const char* key, V& value, const V& before) {
    if (value != before) (*this)(key, value);
  }
  template <typename Fields>
  void Object(const char* key, Fields&& fields) {
    JsonFieldWriter sub;
    fields(sub);
    json_[key] = std::move(sub.json_);
  }
  nlohmann::json json_ = nlohmann::json::object();
};

// Reads the same fields back, strictly: every key present, of its type, none left over.
class JsonFieldReader {
 public:
  JsonFieldReader(const nlohmann::json& json, const std::string& source, std::string path)
      : json_(json), source_(source), path_(std::move(path)) {
    if (!json_.is_object())
      Fail("", "expected a JSON object, got " + std::string(json_.type_name()));
  }

  template <typename V>
  void operator()(const char* key, V& value) {
    const nlohmann::json& j = Get(key);
    if constexpr (std::is_same_v<V, bool>) {
      if (!j.is_boolean()) Fail(key, "expected true or false, got " + j.dump());
      value = j.get<bool>();
    } else if constexpr (std::is_enum_v<V>) {
      if (!j.is_string()) Fail(key, "expected a name (" + EnumNameList<V>() + "), got " + j.dump());
      try {
        value = ParseEnum<V>(j.get<std::string>());
      } catch (const std::invalid_argument& e) {
        Fail(key, e.what());
      }
    } else if constexpr (std::is_integral_v<V>) {
      if (!j.is_number_integer()) Fail(key, "expected an integer, got " + j.dump());
      // nlohmann keeps a non-negative integer as unsigned, a negative one as signed.
      bool fits;
      if (j.is_number_unsigned()) {
        fits = j.get<uint64_t>() <= static_cast<uint64_t>(std::numeric_limits<V>::max());
      } else if constexpr (std::is_signed_v<V>) {
        fits = j.get<int64_t>() >= static_cast<int64_t>(std::numeric_limits<V>::min()) &&
               j.get<int64_t>() <= static_cast<int64_t>(std::numeric_limits<V>::max());
      } else {
        fits = false;  // a negative value for an unsigned field
      }
      if (!fits) Fail(key, "integer out of range: " + j.dump());
      value = j.get<V>();
    } else if constexpr (std::is_floating_point_v<V>) {
      if (!j.is_number()) Fail(key, "expected a number, got " + j.dump());
      value = j.get<V>();
    } else if constexpr (std::is_same_v<V, std::string>) {
      if (!j.is_string()) Fail(key, "expected a string, got " + j.dump());
      value = j.get<std::string>();
    } else {
      static_assert(std::is_same_v<V, std::vector<double>>, "a field type the reader lacks");
      if (!j.is_array() ||
          !std::all_of(j.begin(), j.end(), [](const auto& x) { return x.is_number(); }))
        Fail(key, "expected an array of numbers, got " + j.dump());
      value = j.get<std::vector<double>>();
    }
  }

  // A field added after configurations were first written: absent, it is the value every
  // older run had, so old runs and checkpoints still load.
  template <typename V>
  void Added(const char* key, V& value, const V& before) {
    if (json_.contains(key)) {
      (*this)(key, value);
    } else {
      seen_.push_back(key);
      value = before;
    }
  }

  template <typename Fields>
  void Object(const char* key, Fields&& fields) {
    JsonFieldReader sub(Get(key), source_, Path(key));
    fields(sub);
    sub.Finish();
  }

  void Finish() const {
    for (const auto& [key, value] : json_.items())
      if (std::find(seen_.begin(), seen_.end(), key) == seen_.end())
        Fail(key, "unknown setting (a configuration from another version?)");
  }

 private:
  std::string Path(const std::string& key) const { return path_.empty() ? key : path_ + "." + key; }

  const nlohmann::json& Get(const char* key) {
    seen_.push_back(key);
    const auto it = json_.find(key);
    if (it == json_.end()) Fail(key, "missing");
    return *it;
  }

  [[noreturn]] void Fail(const std::string& key, const std::string& what) const {
    const std::string path = key.empty() ? path_ : Path(key);
    throw ConfigError(source_ + ": " + (path.empty() ? "" : path + ": ") + what);
  }

  const nlohmann::json& json_;
  const std::string& source_;
  std::string path_;
  std::vector<std::string> seen_;
};

// A struct to JSON and back through its field list.
template <typename S, typename Fields>
nlohmann::json WriteStruct(const S& value, Fields fields) {
  S copy = value;
  JsonFieldWriter w;
  fields(w, copy);
  return w.json_;
}

template <typename S, typename Fields>
S ReadStruct(const nlohmann::json& json, const std::string& source, Fields fields) {
  S value;
  JsonFieldReader r(json, source, "");
  fields(r, value);
  r.Finish();
  return value;
}

}  // namespace flowclas::model_io

#endif  // FLOWCLAS_MODEL_IO_JSON_FIELDS_H_
