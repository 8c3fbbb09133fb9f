#ifndef FLOWCLAS_LAYERS_FLOW_SPEC_H_
#define FLOWCLAS_LAYERS_FLOW_SPEC_H_

// A flow as data: an ordered list of registered layers (layers/flow_registry.h) with their
// options, in a short text form that round-trips exactly:
//
//   16x[actnorm, permute, affine_coupling(subnet=residual, clamp=2, clamp_kind=tanh)]
//   actnorm, 4x[invconv, spline_coupling(bins=8, bound=3)]
//
//   flow   := item (',' item)*
//   item   := layer | COUNT 'x' '[' layer (',' layer)* ']'        COUNT >= 1
//   layer  := NAME [ '(' [ KEY '=' VALUE (',' KEY '=' VALUE)* ] ')' ]
//
// Spaces are free between tokens. A whole flow may instead be one named flow (layers/
// named_flows.h: official, glow, fastflow) with options of its own, which expands to its spec.
//
// Canonical text: every layer prints every one of its options (layers/layer_options.h) in its
// type's field order, groups keep their COUNT x [...] form, items are separated by ", " and
// options by ", ". Parsing the canonical text gives the same spec, and printing that gives the
// same text.
//
// Blocks: a layer outside a group is one block; a group of COUNT repeats is COUNT blocks, one per
// repeat. A layer's block index (from 0, in flow order) is its name prefix in the model
// ("3.coupling") and what its type's builder receives (a permutation's seed is seed + block, a
// subnet's kernel may alternate with it), so the official flow's L x [actnorm, permute,
// affine_coupling] builds the very model the flow always built.
//
// Errors are FlowSpecError, one line: flow "TEXT": column N "TOKEN": what (and what is valid).

#include <cstdint>
#include <string>
#include <vector>

#include "layers/layer_options.h"

namespace flowclas {

// The most layers a flow may have (and so the largest repeat count): far above any flow that
// fits in memory, low enough that a typo ("16000x[...]", "fastflow(steps=8e12)") is refused
// before anything is allocated.
constexpr int64_t kMaxFlowLayers = 4096;

struct LayerSpec {
  std::string type;         // a registered name: "affine_coupling"
  LayerOptionList options;  // as written; canonical: every option of the type, in field order
  size_t column = 0;        // where its name starts in the text (from 1), for errors; 0: unknown
};

struct FlowSpecItem {
  int64_t count = 1;     // repeats of `layers`
  bool grouped = false;  // written COUNT x [...] (a bare layer: false, one layer, count 1)
  std::vector<LayerSpec> layers;
};

struct FlowSpec {
  std::vector<FlowSpecItem> items;
};

// The syntax alone: names and options are not checked against the registry.
FlowSpec ParseFlowSpecText(const std::string& text);
std::string FlowSpecText(const FlowSpec& spec);

// The spec with every layer's options canonical (its type's full list); throws FlowSpecError on
// an unknown layer (listing the registered ones and the named flows), an unknown option, a bad
// value, an empty flow or one of more than kMaxFlowLayers layers. `text` names the spec in
// errors.
FlowSpec CanonicalFlowSpec(const FlowSpec& spec, const std::string& text);

// One layer of the flow, flattened: its spec and block index.
struct FlowLayerPlace {
  const LayerSpec* spec;
  int block;
};
std::vector<FlowLayerPlace> FlattenFlowSpec(const FlowSpec& spec);

// The start of an error about `text` at `column` (from 1; 0: the whole spec):
//   flow "TEXT": column 12 "splin":
std::string FlowSpecErrorPrefix(const std::string& text, size_t column);

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_FLOW_SPEC_H_
