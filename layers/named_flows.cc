#include "layers/named_flows.h"

#include <cctype>
#include <functional>

#include "layers/flow_registry.h"

namespace flowclas {
namespace {

// official and glow: L, the coupling's subnet and clamp, defaults from the flags.
struct BlockFlowOptions {
  int64_t blocks;
  SubnetKind subnet;
  double clamp;
  SoftClampKind clamp_kind;
};

template <typename V>
void BlockFlowFields(V& v, BlockFlowOptions& o) {
  v("blocks", o.blocks, "L, the number of blocks (default: --blocks)");
  v("subnet", o.subnet, "the couplings' subnet (default: --subnet)");
  v("clamp", o.clamp, "the couplings' soft clamp (default: --clamp)");
  v("clamp_kind", o.clamp_kind, "the soft clamp's form (default: --clamp_kind)");
}

// fastflow, as anomalib's FastflowModel builds it (anomalib/models/image/fastflow/
// torch_model.py, create_fast_flow_block: 8 steps, hidden ratio 1, clamp 2, kernel 1 on odd steps
// unless conv3x3_only).
struct FastFlowOptions {
  int64_t steps = 8;
  bool conv3x3_only = false;
  double hidden_ratio = 1;
  double clamp = 2;
};

template <typename V>
void FastFlowFields(V& v, FastFlowOptions& o) {
  v("steps", o.steps, "the number of AllInOneBlocks");
  v("conv3x3_only", o.conv3x3_only, "3x3 subnets in every step (false: 1x1 on odd steps)");
  v("hidden_ratio", o.hidden_ratio, "the subnets' hidden channels per input channel");
  v("clamp", o.clamp, "the blocks' affine clamping");
}

BlockFlowOptions BlockDefaults(const NamedFlowDefaults& d) {
  return {d.blocks, d.subnet, d.coupling.clamp, d.coupling.clamp_kind};
}

template <typename Options, typename Fields>
Options ReadNamed(const LayerSpec& given, Options o, Fields fields) {
  LayerOptionReader r(given.options, given.type);
  fields(r, o);
  r.Finish();
  return o;
}

LayerSpec Layer(std::string type, LayerOptionList options = {}) {
  return {std::move(type), std::move(options)};
}

FlowSpec BlockFlow(const char* middle, const BlockFlowOptions& o) {
  if (o.blocks < 1 || o.blocks > kMaxFlowLayers)
    throw FlowSpecError("blocks: must be from 1 to " + std::to_string(kMaxFlowLayers) + ", got " +
                        OptionText(o.blocks));
  FlowSpecItem item{.count = o.blocks, .grouped = true};
  item.layers = {Layer("actnorm"), Layer(middle),
                 Layer("affine_coupling", {{"subnet", NameOf(o.subnet)},
                                           {"clamp", OptionText(o.clamp)},
                                           {"clamp_kind", NameOf(o.clamp_kind)}})};
  return {{item}};
}

FlowSpec FastFlow(const FastFlowOptions& o) {
  if (o.steps < 1 || o.steps > kMaxFlowLayers)
    throw FlowSpecError("steps: must be from 1 to " + std::to_string(kMaxFlowLayers) + ", got " +
                        OptionText(o.steps));
  FlowSpec spec;
  for (int64_t i = 0; i < o.steps; ++i) {
    const int64_t kernel = i % 2 == 1 && !o.conv3x3_only ? 1 : 3;
    FlowSpecItem item;
    item.layers = {Layer("all_in_one", {{"kernel", OptionText(kernel)},
                                        {"hidden_ratio", OptionText(o.hidden_ratio)},
                                        {"clamp", OptionText(o.clamp)}})};
    spec.items.push_back(std::move(item));
  }
  return spec;
}

struct NamedFlowEntry {
  NamedFlow flow;
  std::function<FlowSpec(const LayerSpec& given, const NamedFlowDefaults& d)> expand;
  std::function<std::string(const NamedFlowDefaults& d)> help;
};

template <typename Options, typename Fields>
std::string OptionsHelp(Options o, Fields fields) {
  LayerOptionDoc doc;
  fields(doc, o);
  return doc.text;
}

const std::vector<NamedFlowEntry>& Entries() {
  static const std::vector<NamedFlowEntry> entries = {
      {{"fastflow",
        "FastFlow's flow as anomalib builds it for a CNN backbone: AllInOneBlocks with conv "
        "subnets",
        false},
       [](const LayerSpec& g, const NamedFlowDefaults&) {
         return FastFlow(ReadNamed(g, FastFlowOptions{}, FastFlowFields<LayerOptionReader>));
       },
       [](const NamedFlowDefaults&) {
         return OptionsHelp(FastFlowOptions{}, FastFlowFields<LayerOptionDoc>);
       }},
      {{"glow",
        "L x [actnorm, invconv, affine_coupling]: Glow's actnorm and 1x1 convolution with this "
        "project's coupling (not Glow's sigmoid-scaled one)",
        true},
       [](const LayerSpec& g, const NamedFlowDefaults& d) {
         return BlockFlow("invconv",
                          ReadNamed(g, BlockDefaults(d), BlockFlowFields<LayerOptionReader>));
       },
       [](const NamedFlowDefaults& d) {
         return OptionsHelp(BlockDefaults(d), BlockFlowFields<LayerOptionDoc>);
       }},
      {{"official", "L x [actnorm, permute, affine_coupling]: the FlowCLAS flow", true},
       [](const LayerSpec& g, const NamedFlowDefaults& d) {
         return BlockFlow("permute",
                          ReadNamed(g, BlockDefaults(d), BlockFlowFields<LayerOptionReader>));
       },
       [](const NamedFlowDefaults& d) {
         return OptionsHelp(BlockDefaults(d), BlockFlowFields<LayerOptionDoc>);
       }},
  };
  return entries;
}

const NamedFlowEntry* FindEntry(const std::string& name) {
  for (const NamedFlowEntry& e : Entries())
    if (e.flow.name == name) return &e;
  return nullptr;
}

}  // namespace

std::string NamedFlowNames() {
  std::string names;
  for (const NamedFlowEntry& e : Entries()) names += (names.empty() ? "" : ", ") + e.flow.name;
  return names;
}

const NamedFlow* FindNamedFlow(const std::string& text) {
  FlowSpec spec;
  try {
    spec = ParseFlowSpecText(text);
  } catch (const FlowSpecError&) {
    return nullptr;
  }
  if (spec.items.size() != 1 || spec.items[0].grouped) return nullptr;
  const NamedFlowEntry* e = FindEntry(spec.items[0].layers[0].type);
  return e ? &e->flow : nullptr;
}

FlowSpec ResolveFlowSpec(const std::string& text, const NamedFlowDefaults& defaults) {
  const FlowSpec parsed = ParseFlowSpecText(text);
  if (parsed.items.size() == 1 && !parsed.items[0].grouped)
    if (const NamedFlowEntry* e = FindEntry(parsed.items[0].layers[0].type)) {
      FlowSpec expanded;
      try {
        expanded = e->expand(parsed.items[0].layers[0], defaults);
      } catch (const FlowSpecError& err) {
        throw FlowSpecError(FlowSpecErrorPrefix(text, parsed.items[0].layers[0].column) +
                            err.what());
      }
      return CanonicalFlowSpec(expanded, text);
    }
  return CanonicalFlowSpec(parsed, text);
}

FlowSpec OfficialFlowSpec(const NamedFlowDefaults& defaults) {
  return CanonicalFlowSpec(BlockFlow("permute", BlockDefaults(defaults)), "official");
}

std::string FlowSpecHelp() {
  std::string s = "Flow layers (--flow=\"16x[actnorm, permute, affine_coupling(clamp=2)]\"):\n";
  for (const FlowLayerType* t : FlowLayerTypes())
    s += "  " + t->names.name + ": " + t->names.summary + "\n" + t->help();
  s += "Named flows (--flow=NAME or NAME(option=value, ...)):\n";
  const NamedFlowDefaults d;
  for (const NamedFlowEntry& e : Entries())
    s += "  " + e.flow.name + ": " + e.flow.summary + "\n" + e.help(d);
  return s;
}

}  // namespace flowclas
