#include "export/flow_layer_export.h"

#include <cmath>

#include "export/onnx_ops.h"
#include "layers/actnorm.h"
#include "layers/affine_coupling.h"
#include "layers/permutation.h"

namespace flowclas::export_onnx {
namespace {

// ResidualSubnet (layers/subnets.h): three (GN -> ReLU -> conv), the skip, the last 1x1 conv.
std::string EmitResidualSubnet(OnnxGraph& g, const std::string& x, const Params& p) {
  std::string h = x;
  for (const char* i : {"1", "2", "3"})
    h = EmitConv(g, EmitGroupNormRelu(g, h, p, std::string("subnet.n") + i),
                 Get(p, std::string("subnet.c") + i + ".weight", "ResidualSubnet"), nullptr);
  return EmitConv(g, g.Node("Add", {h, x}), Get(p, "subnet.out.weight", "ResidualSubnet"), nullptr);
}

// SimpleSubnet (layers/subnets.h): conv -> ReLU -> conv, with biases.
std::string EmitSimpleSubnet(OnnxGraph& g, const std::string& x, const Params& p) {
  const std::string h = g.Node("Relu", {EmitConv(g, x, Get(p, "subnet.c1.weight", "SimpleSubnet"),
                                                 &Get(p, "subnet.c1.bias", "SimpleSubnet"))});
  return EmitConv(g, h, Get(p, "subnet.c2.weight", "SimpleSubnet"),
                  &Get(p, "subnet.c2.bias", "SimpleSubnet"));
}

}  // namespace

// Actnorm (layers/actnorm.h): y = (x - b) * exp(-log_s).
EmittedFlowLayer EmitActnorm(OnnxGraph& g, const std::string& x,
                             const FlowLayer<float>& flow_layer) {
  const auto& layer = dynamic_cast<const Actnorm<float>&>(flow_layer);
  const Params p = ParamsOf(layer);
  const Tensor<float>& b = Get(p, "b", "Actnorm");
  const int64_t c = b.numel();
  const std::string centred =
      g.Node("Add", {x, g.Constant(Map(b, [](float v) { return -v; }), PerChannel(c))});
  EmittedFlowLayer out;
  out.y = g.Node(
      "Mul",
      {centred, g.Constant(Map(Get(p, "log_s", "Actnorm"), [](float v) { return std::exp(-v); }),
                           PerChannel(c))});
  for (float log_s : Values(Get(p, "log_s", "Actnorm"))) out.logdet_constant -= log_s;
  return out;
}

// Permutation (layers/permutation.h): y[:, c] = x[:, perm[c]], a 1x1 Conv with a 0/1 matrix.
EmittedFlowLayer EmitPermutation(OnnxGraph& g, const std::string& x,
                                 const FlowLayer<float>& layer) {
  const std::vector<int64_t>& perm = dynamic_cast<const Permutation<float>&>(layer).permutation();
  const int64_t c = static_cast<int64_t>(perm.size());
  Tensor<float> w(Shape{c, c, 1, 1}, 0.0f);
  for (int64_t i = 0; i < c; ++i) w.data()[i * c + perm[i]] = 1.0f;
  return {EmitConv(g, x, w, nullptr)};
}

// AffineCoupling (layers/affine_coupling.h): y = [x1, x2 exp(s) + t], s = clamp tanh(s_raw)
// (or clamp tanh(s_raw / clamp)), (s_raw, t) = subnet(x1).
// The log-det map is sum_c s (1 x 1 x h x w).
EmittedFlowLayer EmitAffineCoupling(OnnxGraph& g, const std::string& x,
                                    const FlowLayer<float>& flow_layer) {
  const auto& layer = dynamic_cast<const AffineCoupling<float>&>(flow_layer);
  const Params p = ParamsOf(layer);
  const int64_t c1 = layer.c1(), c2 = layer.c2(), c = c1 + c2;
  const std::string x1 = SliceChannels(g, x, 0, c1), x2 = SliceChannels(g, x, c1, c);
  const std::string a = dynamic_cast<const ResidualSubnet<float>*>(&layer.subnet())
                            ? EmitResidualSubnet(g, x1, p)
                            : EmitSimpleSubnet(g, x1, p);
  std::string r = SliceChannels(g, a, 0, c2);
  const std::string t = SliceChannels(g, a, c2, 2 * c2);
  const float clamp = static_cast<float>(layer.coupling_options().clamp);
  if (layer.coupling_options().clamp_kind == SoftClampKind::kTanhScaled)
    r = g.Node("Mul", {r, g.Scalar(1.0f / clamp)});
  const std::string s = g.Node("Mul", {g.Node("Tanh", {r}), g.Scalar(clamp)});
  const std::string y2 = g.Node("Add", {g.Node("Mul", {x2, g.Node("Exp", {s})}), t});
  EmittedFlowLayer out;
  out.logdet_map = ChannelSum(g, s, c2);
  onnx::NodeProto* n;
  out.y = g.Node("Concat", {x1, y2}, &n);
  OnnxGraph::SetInt(n, "axis", 1);
  return out;
}

}  // namespace flowclas::export_onnx
