#ifndef FLOWCLAS_EXPORT_ONNX_GRAPH_H_
#define FLOWCLAS_EXPORT_ONNX_GRAPH_H_

// OnnxGraph: a thin builder over ONNX's own protobuf schema (onnx::GraphProto from Debian's
// libonnx-dev, serialised by protobuf): named constants (initializers) and nodes with generated,
// unique output names. The layer-by-layer mapping lives in onnx_export.cc; nothing here knows
// about FlowCLAS.
//
//   OnnxGraph g(&model_proto);
//   const std::string x = g.Input("features", {1, 256, 32, 64});
//   const std::string y = g.Node("Relu", {x});
//   g.Output(y, "relu", {1, 256, 32, 64});

#include <onnx/onnx_pb.h>  // ONNX_API, then onnx-ml.pb.h (ONNX_ML)

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace flowclas::export_onnx {

class OnnxGraph {
 public:
  // Generated names are <prefix><op>_<n>: builders that add to one graph need distinct prefixes.
  explicit OnnxGraph(onnx::GraphProto* graph, std::string prefix = "flowclas_")
      : graph_(graph), prefix_(std::move(prefix)) {}

  std::string Input(const std::string& name, const std::vector<int64_t>& dims);
  // Renames `value` to `name` (an Identity node) and declares it a graph output.
  void Output(const std::string& value, const std::string& name, const std::vector<int64_t>& dims);

  // A float initializer of the given dims (values.size() == their product).
  std::string Constant(const std::vector<float>& values, const std::vector<int64_t>& dims);
  std::string Scalar(float value) { return Constant({value}, {}); }
  std::string Int64s(const std::vector<int64_t>& values);  // a 1-D int64 initializer

  // One node; returns its (single) output's name. Attributes are set on the returned node.
  std::string Node(const std::string& op, const std::vector<std::string>& inputs,
                   onnx::NodeProto** node = nullptr);

  static void SetInts(onnx::NodeProto* node, const std::string& name,
                      const std::vector<int64_t>& values);
  static void SetInt(onnx::NodeProto* node, const std::string& name, int64_t value);
  static void SetString(onnx::NodeProto* node, const std::string& name, const std::string& value);

 private:
  std::string Fresh(const std::string& stem);
  onnx::GraphProto* graph_;
  std::string prefix_;
  int64_t counter_ = 0;
};

}  // namespace flowclas::export_onnx

#endif  // FLOWCLAS_EXPORT_ONNX_GRAPH_H_
