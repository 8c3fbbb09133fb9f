#include "export/flow_layer_export.h"
#include "export/onnx_ops.h"
#include "graph/ops/pointwise.h"
#include "layers/all_in_one.h"

namespace flowclas::export_onnx {

// AllInOne (layers/all_in_one.h), FrEIA's AllInOneBlock:
//   a = 0.1 subnet(x1), s = clamp tanh(a[:, :C2]), u = [x1, x2 exp(s) + a[:, C2:]],
//   y = (u * scale + offset)[:, perm]
// The permutation is a 1x1 Conv with a 0/1 matrix (EmitPermutation). The log-det map is sum_c s;
// sum_c log scale is a constant per pixel.
EmittedFlowLayer EmitAllInOne(OnnxGraph& g, const std::string& x,
                              const FlowLayer<float>& flow_layer) {
  const auto& layer = dynamic_cast<const AllInOne<float>&>(flow_layer);
  const Params p = ParamsOf(layer);
  const char* who = "AllInOne";
  const int64_t c1 = layer.c1(), c2 = layer.c2(), c = c1 + c2;
  const std::string x1 = SliceChannels(g, x, 0, c1), x2 = SliceChannels(g, x, c1, c);
  // FastFlowSubnet: conv -> ReLU -> conv, with biases.
  const std::string h = g.Node(
      "Relu", {EmitConv(g, x1, Get(p, "subnet.c1.weight", who), &Get(p, "subnet.c1.bias", who))});
  const std::string a = g.Node(
      "Mul", {EmitConv(g, h, Get(p, "subnet.c2.weight", who), &Get(p, "subnet.c2.bias", who)),
              g.Scalar(0.1f)});
  const std::string s = g.Node("Mul", {g.Node("Tanh", {SliceChannels(g, a, 0, c2)}),
                                       g.Scalar(static_cast<float>(layer.options().clamp))});
  const std::string y2 =
      g.Node("Add", {g.Node("Mul", {x2, g.Node("Exp", {s})}), SliceChannels(g, a, c2, 2 * c2)});
  onnx::NodeProto* concat;
  const std::string u = g.Node("Concat", {x1, y2}, &concat);
  OnnxGraph::SetInt(concat, "axis", 1);
  // The scale as the float model computes it: exp of its log scale.
  const Tensor<float> log_scale = AllInOne<float>::LogScale(Get(p, "global_scale", who));
  const std::string v = EmitChannelAffine(g, u, Exp(log_scale), Get(p, "global_offset", who));
  EmittedFlowLayer out;
  out.y = EmitPermutation(g, v, layer.permutation()).y;
  out.logdet_map = ChannelSum(g, s, c2);
  for (float l : Values(log_scale)) out.logdet_constant += l;
  return out;
}

}  // namespace flowclas::export_onnx
