#include "encoders/encoder_factory.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "encoders/builtin_encoder.h"
#include "encoders/dinov2_encoder.h"
#include "encoders/onnx_encoder.h"
#include "graph/spec_text.h"

namespace flowclas::encoders {

namespace fs = std::filesystem;

std::vector<std::string> CommittedEncoderNames() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(EncoderDescriptionDir(), ec))
    if (e.path().extension() == ".json") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::unique_ptr<Encoder> OpenEncoder(const std::string& spec) {
  ParsedSpec p = ParseSpec(spec);
  auto take = [&](const std::string& key) {
    auto it = p.options.find(key);
    if (it == p.options.end()) return std::string();
    std::string v = it->second;
    p.options.erase(it);
    return v;
  };
  if (p.kind == "builtin") {
    if (!p.options.empty() || !p.path.empty())
      throw std::runtime_error("encoder spec \"" + spec + "\": builtin takes no options");
    return std::make_unique<BuiltinEncoder>();
  }
  if (p.kind == "dinov2") {
    // dinov2:MODEL:FILE[,key=value...] (options may also sit before the first ':').
    const size_t colon = p.path.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == p.path.size())
      throw std::runtime_error("encoder spec \"" + spec +
                               "\": expected dinov2:MODEL:WEIGHTS[,rein=PATH][,tap=TAP]");
    Dinov2EncoderOptions d;
    d.model = p.path.substr(0, colon);
    std::string rest = p.path.substr(colon + 1);
    size_t comma = rest.find(',');
    d.weights = rest.substr(0, comma);
    while (comma != std::string::npos) {
      const size_t next = rest.find(',', comma + 1);
      const std::string part =
          rest.substr(comma + 1, next == std::string::npos ? next : next - comma - 1);
      const size_t eq = part.find('=');
      if (eq == std::string::npos || eq == 0)
        throw std::runtime_error("encoder spec \"" + spec + "\": option \"" + part +
                                 "\" is not key=value");
      p.options[part.substr(0, eq)] = part.substr(eq + 1);
      comma = next;
    }
    d.rein = take("rein");
    d.tap = take("tap");
    d.interpolate = take("interpolate");
    const std::string heads = take("heads");
    if (!heads.empty()) d.heads = std::stoi(heads);
    if (!p.options.empty())
      throw std::runtime_error("encoder spec \"" + spec + "\": unknown option \"" +
                               p.options.begin()->first + "\" (rein, tap, heads, interpolate)");
    return std::make_unique<Dinov2Encoder>(d);
  }
  OnnxEncoderOptions o;
  o.tap = take("tap");
  o.model_dir = take("model_dir");
  if (!p.options.empty())
    throw std::runtime_error("encoder spec \"" + spec + "\": unknown option \"" +
                             p.options.begin()->first + "\"");
  std::string json;
  if (p.kind == "onnx") {
    if (p.path.empty()) throw std::runtime_error("encoder spec \"" + spec + "\": onnx:DESC.json");
    json = p.path;
  } else {
    json = (fs::path(EncoderDescriptionDir()) / (p.kind + ".json")).string();
    if (!fs::exists(json)) {
      std::string known = "builtin, onnx:FILE.json, dinov2:MODEL:WEIGHTS";
      for (const auto& n : CommittedEncoderNames()) known += ", " + n;
      throw std::runtime_error("encoder spec \"" + spec + "\": unknown encoder (" + known + ")");
    }
  }
  return std::make_unique<OnnxEncoder>(LoadEncoderDescription(json), o);
}

}  // namespace flowclas::encoders
