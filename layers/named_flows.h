#ifndef FLOWCLAS_LAYERS_NAMED_FLOWS_H_
#define FLOWCLAS_LAYERS_NAMED_FLOWS_H_

// Named flows: a whole flow spec by one name, with options of its own.
//
//   official   L x [actnorm, permute, affine_coupling(subnet, clamp, clamp_kind)]   (FlowCLAS)
//   glow       L x [actnorm, invconv, affine_coupling(subnet, clamp, clamp_kind)]: Glow's actnorm
//              and invertible 1x1 convolution with this project's coupling, which is not Glow's
//              own (Glow scales by sigmoid(s + 2); ours by exp of a soft-clamped s)
//   fastflow   FastFlow's flow as anomalib builds it for a CNN backbone: `steps` AllInOneBlocks,
//              hidden ratio 1, clamp 2, the subnets' kernels alternating 3x3 / 1x1 (anomalib's
//              default for ResNet-18) or 3x3 only (conv3x3_only=true)
//
// L, the subnet and the clamp of official and glow come from NamedFlowDefaults, which
// flowclas_train fills from --blocks, --subnet, --clamp and --clamp_kind; each is also an option
// of the name (glow(blocks=4)). ResolveFlowSpec turns any flow text, named or not, into the
// canonical spec (layers/flow_spec.h), which is what a run records.

#include <string>
#include <vector>

#include "layers/affine_coupling.h"
#include "layers/flow_spec.h"
#include "layers/subnets.h"

namespace flowclas {

struct NamedFlowDefaults {
  int64_t blocks = 16;
  SubnetKind subnet = SubnetKind::kResidual;
  CouplingOptions coupling;
};

struct NamedFlow {
  std::string name;
  std::string summary;
  // Whether it reads NamedFlowDefaults (then --blocks and the rest apply to it).
  bool takes_defaults;
};

std::string NamedFlowNames();  // "fastflow, glow, official"

// The canonical spec of `text`: a named flow expanded, or a spec with every option filled in.
// Throws FlowSpecError (one line, naming the token).
FlowSpec ResolveFlowSpec(const std::string& text, const NamedFlowDefaults& defaults = {});
// The named flow `text` names, if it is one (its first word); null otherwise.
const NamedFlow* FindNamedFlow(const std::string& text);

// The official flow's spec: what the flow of FlowOptions without a spec is.
FlowSpec OfficialFlowSpec(const NamedFlowDefaults& defaults);

// --help: the layers with their options, then the named flows with theirs.
std::string FlowSpecHelp();

}  // namespace flowclas

#endif  // FLOWCLAS_LAYERS_NAMED_FLOWS_H_
