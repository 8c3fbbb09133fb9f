#include "layers/flow_registry.h"

namespace flowclas {

const std::vector<const FlowLayerType*>& FlowLayerTypes() {
  // One line per layer type: its registration is in its own .cc.
  // clang-format off
  static const std::vector<const FlowLayerType*> types = {
      &ActnormType(),
      &AffineCouplingType(),
      &AllInOneType(),
      &InvConvType(),
      &PermutationType(),
      &SplineCouplingType(),
  };
  // clang-format on
  return types;
}

const FlowLayerType* FindFlowLayerType(const std::string& name) {
  for (const FlowLayerType* t : FlowLayerTypes())
    if (t->names.name == name) return t;
  return nullptr;
}

std::string FlowLayerTypeNames() {
  std::string names;
  for (const FlowLayerType* t : FlowLayerTypes())
    names += (names.empty() ? "" : ", ") + t->names.name;
  return names;
}

}  // namespace flowclas
