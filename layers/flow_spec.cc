#include "layers/flow_spec.h"

#include <cctype>

#include "layers/flow_registry.h"
#include "layers/named_flows.h"

namespace flowclas {
namespace {

class Parser {
 public:
  explicit Parser(const std::string& text) : text_(text) {}

  FlowSpec Flow() {
    FlowSpec spec;
    Skip();
    if (pos_ == text_.size()) Fail("an empty flow (give at least one layer)");
    for (;;) {
      spec.items.push_back(Item());
      Skip();
      if (pos_ == text_.size()) return spec;
      Expect(',', "',' between layers");
    }
  }

 private:
  FlowSpecItem Item() {
    FlowSpecItem item;
    Skip();
    if (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) {
      const size_t start = pos_;
      while (pos_ < text_.size() && std::isdigit(static_cast<unsigned char>(text_[pos_]))) ++pos_;
      const std::string digits = text_.substr(start, pos_ - start);
      if (!ParseOptionText(digits, &item.count) || item.count < 1 || item.count > kMaxFlowLayers)
        Fail("a repeat count from 1 to " + std::to_string(kMaxFlowLayers), start);
      Skip();
      Expect('x', "'x' after the repeat count (COUNTx[...])");
      Skip();
      Expect('[', "'[' after COUNTx");
      item.grouped = true;
      for (;;) {
        item.layers.push_back(Layer());
        Skip();
        if (Next(']')) break;
        Expect(',', "',' or ']' in a group");
      }
      return item;
    }
    item.layers.push_back(Layer());
    return item;
  }

  LayerSpec Layer() {
    Skip();
    LayerSpec layer;
    layer.column = pos_ + 1;
    layer.type = Name("a layer name");
    Skip();
    if (!Next('(')) return layer;
    Skip();
    if (Next(')')) return layer;
    for (;;) {
      Skip();
      const size_t key_at = pos_;
      const std::string key = Name("an option name");
      for (const auto& [k, v] : layer.options)
        if (k == key) Fail("option \"" + key + "\" given twice", key_at);
      Skip();
      Expect('=', "'=' after option \"" + key + "\"");
      Skip();
      const size_t value_at = pos_;
      while (pos_ < text_.size() && !std::isspace(static_cast<unsigned char>(text_[pos_])) &&
             std::string(",()[]=").find(text_[pos_]) == std::string::npos)
        ++pos_;
      if (pos_ == value_at) Fail("a value for option \"" + key + "\"", value_at);
      layer.options.emplace_back(key, text_.substr(value_at, pos_ - value_at));
      Skip();
      if (Next(')')) return layer;
      Expect(',', "',' or ')' after an option");
    }
  }

  std::string Name(const std::string& what) {
    const size_t start = pos_;
    while (pos_ < text_.size() &&
           (std::isalnum(static_cast<unsigned char>(text_[pos_])) || text_[pos_] == '_'))
      ++pos_;
    if (pos_ == start || std::isdigit(static_cast<unsigned char>(text_[start])))
      Fail("expected " + what, start);
    return text_.substr(start, pos_ - start);
  }

  void Skip() {
    while (pos_ < text_.size() && std::isspace(static_cast<unsigned char>(text_[pos_]))) ++pos_;
  }
  bool Next(char c) {
    if (pos_ < text_.size() && text_[pos_] == c) {
      ++pos_;
      return true;
    }
    return false;
  }
  void Expect(char c, const std::string& what) {
    if (!Next(c)) Fail("expected " + what);
  }
  [[noreturn]] void Fail(const std::string& what) { Fail(what, pos_); }
  [[noreturn]] void Fail(const std::string& what, size_t at) {
    throw FlowSpecError(FlowSpecErrorPrefix(text_, at + 1) + what);
  }

  const std::string& text_;
  size_t pos_ = 0;
};

std::string OptionsText(const LayerOptionList& options) {
  if (options.empty()) return "";
  std::string s = "(";
  for (size_t i = 0; i < options.size(); ++i)
    s += (i ? ", " : "") + options[i].first + "=" + options[i].second;
  return s + ")";
}

}  // namespace

std::string FlowSpecErrorPrefix(const std::string& text, size_t column) {
  std::string token;
  if (column >= 1 && column <= text.size()) {
    size_t end = column - 1;
    while (end < text.size() && (std::isalnum(static_cast<unsigned char>(text[end])) ||
                                 text[end] == '_' || text[end] == '.' || text[end] == '-'))
      ++end;
    token = text.substr(column - 1, std::max<size_t>(end, column) - (column - 1));
  }
  std::string prefix = "flow \"" + text + "\": ";
  if (column >= 1) {
    prefix += "column " + std::to_string(column);
    if (column > text.size())
      prefix += " (the end)";
    else if (!token.empty())
      prefix += " \"" + token + "\"";
    prefix += ": ";
  }
  return prefix;
}

FlowSpec ParseFlowSpecText(const std::string& text) { return Parser(text).Flow(); }

std::string FlowSpecText(const FlowSpec& spec) {
  std::string s;
  for (size_t i = 0; i < spec.items.size(); ++i) {
    const FlowSpecItem& item = spec.items[i];
    s += i ? ", " : "";
    if (item.grouped) s += std::to_string(item.count) + "x[";
    for (size_t k = 0; k < item.layers.size(); ++k)
      s += (k ? ", " : "") + item.layers[k].type + OptionsText(item.layers[k].options);
    if (item.grouped) s += "]";
  }
  return s;
}

FlowSpec CanonicalFlowSpec(const FlowSpec& spec, const std::string& text) {
  if (spec.items.empty()) throw FlowSpecError("flow \"" + text + "\": an empty flow");
  int64_t layers = 0;
  for (const FlowSpecItem& item : spec.items)
    layers += item.count * static_cast<int64_t>(item.layers.size());  // each count <= 4096
  if (layers > kMaxFlowLayers)
    throw FlowSpecError("flow \"" + text + "\": " + std::to_string(layers) +
                        " layers (a flow has at most " + std::to_string(kMaxFlowLayers) + ")");
  FlowSpec out = spec;
  for (FlowSpecItem& item : out.items)
    for (LayerSpec& layer : item.layers) {
      const FlowLayerType* type = FindFlowLayerType(layer.type);
      if (!type)
        throw FlowSpecError(
            FlowSpecErrorPrefix(text, layer.column) + "unknown layer \"" + layer.type +
            "\" (layers: " + FlowLayerTypeNames() +
            "; a whole flow may also be one of the named flows: " + NamedFlowNames() + ")");
      try {
        layer.options = type->canonical(layer.options);
      } catch (const FlowSpecError& e) {
        throw FlowSpecError(FlowSpecErrorPrefix(text, layer.column) + e.what());
      }
    }
  return out;
}

std::vector<FlowLayerPlace> FlattenFlowSpec(const FlowSpec& spec) {
  std::vector<FlowLayerPlace> out;
  int block = 0;
  for (const FlowSpecItem& item : spec.items)
    for (int64_t r = 0; r < item.count; ++r, ++block)
      for (const LayerSpec& layer : item.layers) out.push_back({&layer, block});
  return out;
}

}  // namespace flowclas
