#include "export/onnx_graph.h"

#include <stdexcept>

namespace flowclas::export_onnx {
namespace {

void SetFloatTensorType(onnx::ValueInfoProto* info, const std::vector<int64_t>& dims) {
  onnx::TypeProto_Tensor* t = info->mutable_type()->mutable_tensor_type();
  t->set_elem_type(onnx::TensorProto::FLOAT);
  for (int64_t d : dims) t->mutable_shape()->add_dim()->set_dim_value(d);
}

}  // namespace

std::string OnnxGraph::Fresh(const std::string& stem) {
  return prefix_ + stem + "_" + std::to_string(counter_++);
}

std::string OnnxGraph::Input(const std::string& name, const std::vector<int64_t>& dims) {
  onnx::ValueInfoProto* in = graph_->add_input();
  in->set_name(name);
  SetFloatTensorType(in, dims);
  return name;
}

void OnnxGraph::Output(const std::string& value, const std::string& name,
                       const std::vector<int64_t>& dims) {
  onnx::NodeProto* node = graph_->add_node();
  node->set_op_type("Identity");
  node->set_name(name);
  node->add_input(value);
  node->add_output(name);
  onnx::ValueInfoProto* out = graph_->add_output();
  out->set_name(name);
  SetFloatTensorType(out, dims);
}

std::string OnnxGraph::Constant(const std::vector<float>& values,
                                const std::vector<int64_t>& dims) {
  int64_t n = 1;
  for (int64_t d : dims) n *= d;
  if (n != static_cast<int64_t>(values.size()))
    throw std::logic_error("OnnxGraph::Constant: " + std::to_string(values.size()) +
                           " values for " + std::to_string(n) + " entries");
  onnx::TensorProto* t = graph_->add_initializer();
  t->set_name(Fresh("const"));
  t->set_data_type(onnx::TensorProto::FLOAT);
  for (int64_t d : dims) t->add_dims(d);
  // raw_data is little-endian float32, as on every machine this builds for.
  t->set_raw_data(values.data(), values.size() * sizeof(float));
  return t->name();
}

std::string OnnxGraph::Int64s(const std::vector<int64_t>& values) {
  onnx::TensorProto* t = graph_->add_initializer();
  t->set_name(Fresh("ints"));
  t->set_data_type(onnx::TensorProto::INT64);
  t->add_dims(static_cast<int64_t>(values.size()));
  for (int64_t v : values) t->add_int64_data(v);
  return t->name();
}

std::string OnnxGraph::Node(const std::string& op, const std::vector<std::string>& inputs,
                            onnx::NodeProto** node) {
  onnx::NodeProto* n = graph_->add_node();
  n->set_op_type(op);
  const std::string out = Fresh(op);
  n->set_name(out);
  for (const std::string& in : inputs) n->add_input(in);
  n->add_output(out);
  if (node) *node = n;
  return out;
}

void OnnxGraph::SetInts(onnx::NodeProto* node, const std::string& name,
                        const std::vector<int64_t>& values) {
  onnx::AttributeProto* a = node->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INTS);
  for (int64_t v : values) a->add_ints(v);
}

void OnnxGraph::SetInt(onnx::NodeProto* node, const std::string& name, int64_t value) {
  onnx::AttributeProto* a = node->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::INT);
  a->set_i(value);
}

void OnnxGraph::SetString(onnx::NodeProto* node, const std::string& name,
                          const std::string& value) {
  onnx::AttributeProto* a = node->add_attribute();
  a->set_name(name);
  a->set_type(onnx::AttributeProto::STRING);
  a->set_s(value);
}

}  // namespace flowclas::export_onnx
