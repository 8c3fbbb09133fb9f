#include "data/encoder_factory.h"

#include <algorithm>
#include <filesystem>
#include <stdexcept>

#include "data/builtin_encoder.h"
#include "data/dataset_spec.h"
#include "data/onnx_encoder.h"

namespace flowclas::data {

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
      std::string known = "builtin, onnx:FILE.json";
      for (const auto& n : CommittedEncoderNames()) known += ", " + n;
      throw std::runtime_error("encoder spec \"" + spec + "\": unknown encoder (" + known + ")");
    }
  }
  return std::make_unique<OnnxEncoder>(LoadEncoderDescription(json), o);
}

}  // namespace flowclas::data
