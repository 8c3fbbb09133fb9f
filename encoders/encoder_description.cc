#include "encoders/encoder_description.h"

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>

namespace flowclas::encoders {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

// An integer field that must fit an int: nlohmann's own conversion (j.get<int>()) casts a JSON
// float such as 4e48 straight to int, undefined behaviour (a fuzz finding).
int IntField(const json& j, const std::string& key, int def, const std::string& where,
             const std::function<void(const std::string&)>& fail) {
  auto it = j.find(key);
  if (it == j.end()) return def;
  if (!it->is_number_integer() ||
      (it->is_number_unsigned() ? it->get<uint64_t>() > uint64_t(std::numeric_limits<int>::max())
                                : it->get<int64_t>() < std::numeric_limits<int>::min() ||
                                      it->get<int64_t>() > std::numeric_limits<int>::max()))
    fail(where + key + " must be an integer (got " + it->dump() + ")");
  return static_cast<int>(it->get<int64_t>());
}

}  // namespace

EncoderDescription ParseEncoderDescription(const std::string& text, const std::string& source) {
  auto fail = [&](const std::string& what) {
    throw std::runtime_error(source + ": encoder description: " + what);
  };
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    fail(std::string("malformed JSON: ") + e.what());
  }
  if (!j.is_object()) fail("must be a JSON object");
  EncoderDescription d;
  d.source_file = source;
  try {
    d.name = j.at("name").get<std::string>();
    d.model = j.at("model").get<std::string>();
    d.input_multiple = IntField(j, "input_multiple", 32, "", fail);
    const std::string order = j.value("channel_order", std::string("rgb"));
    if (order != "rgb" && order != "bgr") fail("channel_order must be \"rgb\" or \"bgr\"");
    d.bgr = order == "bgr";
    d.scale = j.value("scale", 1.0 / 255.0);
    d.mean = j.value("mean", std::vector<double>{0, 0, 0});
    d.std = j.value("std", std::vector<double>{1, 1, 1});
    for (const auto& [tap_name, t] : j.at("taps").items()) {
      EncoderTap tap;
      if (!t.is_object()) fail("tap " + tap_name + " must be an object");
      const std::string where = "tap " + tap_name + ": ";
      if (!t.contains("channels") || !t.contains("stride"))
        fail(where + "needs channels and stride");
      tap.channels = IntField(t, "channels", 0, where, fail);
      tap.stride = IntField(t, "stride", 0, where, fail);
      const std::string layout = t.value("layout", std::string("nchw"));
      if (layout != "nchw" && layout != "tokens")
        fail("tap " + tap_name + ": layout must be \"nchw\" or \"tokens\"");
      tap.tokens = layout == "tokens";
      tap.prefix_tokens = IntField(t, "prefix_tokens", 0, where, fail);
      if (tap.channels <= 0 || tap.stride <= 0 || tap.prefix_tokens < 0)
        fail("tap " + tap_name + ": channels and stride must be positive");
      d.taps[tap_name] = tap;
    }
    d.default_tap = j.value("default_tap", d.taps.empty() ? std::string() : d.taps.begin()->first);
  } catch (const json::exception& e) {
    fail(std::string("missing or mistyped field: ") + e.what());
  }
  if (d.taps.empty()) fail("no taps");
  if (!d.taps.count(d.default_tap)) fail("default_tap \"" + d.default_tap + "\" is not a tap");
  if (d.mean.size() != 3 || d.std.size() != 3) fail("mean and std need 3 values");
  for (double s : d.std)
    if (!(s != 0)) fail("std values must be nonzero");
  if (d.input_multiple <= 0) fail("input_multiple must be positive");
  for (const auto& [name, tap] : d.taps)
    if (d.input_multiple % tap.stride != 0)
      fail("input_multiple " + std::to_string(d.input_multiple) + " is not a multiple of tap " +
           name + "'s stride " + std::to_string(tap.stride));
  return d;
}

EncoderDescription LoadEncoderDescription(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error(path + ": cannot open encoder description");
  std::stringstream ss;
  ss << in.rdbuf();
  return ParseEncoderDescription(ss.str(), path);
}

std::string EncoderDescriptionDir() {
  const char* env = std::getenv("FLOWCLAS_ENCODER_DIR");
  if (env && *env) return env;
  std::error_code ec;
  if (fs::is_directory(FLOWCLAS_ENCODER_DESCRIPTION_DIR, ec))
    return FLOWCLAS_ENCODER_DESCRIPTION_DIR;
  return FLOWCLAS_INSTALLED_ENCODER_DIR;
}

std::string ResolveModelPath(const EncoderDescription& d, const std::string& model_dir) {
  std::vector<fs::path> candidates;
  const fs::path model(d.model);
  if (model.is_absolute()) {
    candidates.push_back(model);
  } else {
    if (!model_dir.empty()) candidates.push_back(fs::path(model_dir) / model);
    if (!d.source_file.empty()) candidates.push_back(fs::path(d.source_file).parent_path() / model);
    const char* env = std::getenv("FLOWCLAS_SHARED_DIR");
    if (env && *env) candidates.push_back(fs::path(env) / "data" / "encoders" / model);
    candidates.push_back(fs::path(FLOWCLAS_DEFAULT_SHARED_DIR) / "data" / "encoders" / model);
  }
  std::string tried;
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c.string();
    tried += (tried.empty() ? "" : ", ") + c.string();
  }
  throw std::runtime_error((d.source_file.empty() ? d.name : d.source_file) + ": model file " +
                           d.model + " not found (tried " + tried + ")");
}

}  // namespace flowclas::encoders
