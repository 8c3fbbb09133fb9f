#ifndef FLOWCLAS_EXPORT_FLOW_LAYER_EXPORT_H_
#define FLOWCLAS_EXPORT_FLOW_LAYER_EXPORT_H_

// The flow layers' ONNX mappings, by registered type name (layers/flow_registry.h). A layer type
// that has one writes an emitter in its own export/<layer>_export.cc and adds one line to the
// table in flow_layer_export.cc; a type without one is "not exportable", which ScoringModel
// (export/onnx_export.h) and flowclas_export report by the layer's name and place.
//
// An emitter gets the graph, its input's name (1 x C x h x w) and the layer (its dynamic type is
// the registered type's class), and gives its output's name and its log-det: a per-pixel map
// (1 x 1 x h x w) when the log-det depends on the input, a constant per pixel when it does not
// (Actnorm's -sum log_s), or both. Only ops OpenCV 4.6's ONNX importer runs may be used (opset
// 11; export/onnx_ops.h has the shared pieces).

#include <string>
#include <vector>

#include "export/onnx_graph.h"
#include "layers/flow_layer.h"

namespace flowclas::export_onnx {

struct EmittedFlowLayer {
  std::string y;
  std::string logdet_map;      // "" when the log-det is only the constant below
  double logdet_constant = 0;  // added to every pixel's log-det
};

using FlowLayerEmitter = EmittedFlowLayer (*)(OnnxGraph& g, const std::string& x,
                                              const FlowLayer<float>& layer);

struct FlowLayerExport {
  const char* type;  // the registered name: "affine_coupling"
  FlowLayerEmitter emit;
};

const std::vector<FlowLayerExport>& FlowLayerExports();
// The emitter of registered type `type`; null: the layer is not exportable.
FlowLayerEmitter FindFlowLayerEmitter(const std::string& type);

// The emitters (each in its layer's export/*_export.cc).
EmittedFlowLayer EmitActnorm(OnnxGraph& g, const std::string& x, const FlowLayer<float>& layer);
EmittedFlowLayer EmitPermutation(OnnxGraph& g, const std::string& x, const FlowLayer<float>& layer);
EmittedFlowLayer EmitAffineCoupling(OnnxGraph& g, const std::string& x,
                                    const FlowLayer<float>& layer);
EmittedFlowLayer EmitAllInOne(OnnxGraph& g, const std::string& x, const FlowLayer<float>& layer);
EmittedFlowLayer EmitInvConv(OnnxGraph& g, const std::string& x, const FlowLayer<float>& layer);

}  // namespace flowclas::export_onnx

#endif  // FLOWCLAS_EXPORT_FLOW_LAYER_EXPORT_H_
