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
  const ParsedSpec p = ParseSpec(spec, SpecPathEnd::kFirstComma);
  SpecOptions o(p, spec);
  if (p.kind == "builtin") {
    o.Done();
    if (!p.path.empty()) o.Fail("builtin takes no path");
    return std::make_unique<BuiltinEncoder>();
  }
  if (p.kind == "dinov2") {
    const size_t colon = p.path.find(':');
    if (colon == std::string::npos || colon == 0 || colon + 1 == p.path.size())
      o.Fail("expected dinov2:MODEL:WEIGHTS[,rein=PATH][,tap=TAP][,heads=N][,interpolate=MODE]");
    Dinov2EncoderOptions d;
    d.model = p.path.substr(0, colon);
    d.weights = p.path.substr(colon + 1);
    d.rein = o.Str("rein", "");
    d.tap = o.Str("tap", "");
    d.heads = static_cast<int>(o.Int("heads", 0));
    d.interpolate = o.Str("interpolate", "");
    o.Done();
    return std::make_unique<Dinov2Encoder>(d);
  }
  std::string json;
  if (p.kind == "onnx") {
    if (p.path.empty()) o.Fail("onnx needs its description: onnx:DESC.json");
    json = p.path;
  } else {
    json = (fs::path(EncoderDescriptionDir()) / (p.kind + ".json")).string();
    if (!fs::exists(json)) {
      std::string known = "builtin, onnx:FILE.json, dinov2:MODEL:WEIGHTS";
      for (const auto& n : CommittedEncoderNames()) known += ", " + n;
      o.Fail("unknown encoder (" + known + ")");
    }
    if (!p.path.empty()) o.Fail(p.kind + " takes no path");
  }
  OnnxEncoderOptions e;
  e.tap = o.Str("tap", "");
  e.model_dir = o.Str("model_dir", "");
  o.Done();
  return std::make_unique<OnnxEncoder>(LoadEncoderDescription(json), e);
}

}  // namespace flowclas::encoders
