#include "export/flow_layer_export.h"

namespace flowclas::export_onnx {

const std::vector<FlowLayerExport>& FlowLayerExports() {
  // One line per exportable layer type.
  static const std::vector<FlowLayerExport> exports = {
      {"actnorm", &EmitActnorm},     {"affine_coupling", &EmitAffineCoupling},
      {"all_in_one", &EmitAllInOne}, {"invconv", &EmitInvConv},
      {"permute", &EmitPermutation},
  };
  return exports;
}

FlowLayerEmitter FindFlowLayerEmitter(const std::string& type) {
  for (const FlowLayerExport& e : FlowLayerExports())
    if (type == e.type) return e.emit;
  return nullptr;
}

}  // namespace flowclas::export_onnx
