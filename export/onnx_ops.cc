#include "export/onnx_ops.h"

#include <stdexcept>

namespace flowclas::export_onnx {

Params ParamsOf(const Module<float>& m) {
  Params out;
  const std::vector<Var<float>> vars = m.Parameters();
  const std::vector<std::string> names = m.ParameterNames();
  for (size_t i = 0; i < vars.size(); ++i) out[names[i]] = &vars[i].value();
  return out;
}

const Tensor<float>& Get(const Params& p, const std::string& name, const std::string& who) {
  const auto it = p.find(name);
  if (it == p.end())
    throw std::invalid_argument("ONNX export: " + who + " has no parameter " + name);
  return *it->second;
}

std::vector<float> Values(const Tensor<float>& t) { return {t.data(), t.data() + t.numel()}; }

std::vector<int64_t> PerChannel(int64_t c) { return {1, c, 1, 1}; }

// A k x k 'same' convolution (layers/conv2d_layer.h); bias may be null.
std::string EmitConv(OnnxGraph& g, const std::string& x, const Tensor<float>& weight,
                     const Tensor<float>* bias) {
  const int64_t k = weight.dim(2);
  std::vector<std::string> in = {x,
                                 g.Constant(Values(weight), {weight.dim(0), weight.dim(1), k, k})};
  if (bias) in.push_back(g.Constant(Values(*bias), {bias->numel()}));
  onnx::NodeProto* n;
  const std::string y = g.Node("Conv", in, &n);
  OnnxGraph::SetInts(n, "kernel_shape", {k, k});
  OnnxGraph::SetInts(n, "pads", {k / 2, k / 2, k / 2, k / 2});
  return y;
}

// 1x1 Conv C -> 1 with weights 1/C: the mean over channels, 1 x 1 x h x w.
std::string ChannelMean(OnnxGraph& g, const std::string& x, int64_t c) {
  Tensor<float> w(Shape{1, c, 1, 1}, 1.0f / static_cast<float>(c));
  return EmitConv(g, x, w, nullptr);
}

// 1x1 Conv 1 -> C with weights 1: a one-channel map copied to C channels.
std::string ToChannels(OnnxGraph& g, const std::string& x, int64_t c) {
  Tensor<float> w(Shape{c, 1, 1, 1}, 1.0f);
  return EmitConv(g, x, w, nullptr);
}

std::string ChannelSum(OnnxGraph& g, const std::string& x, int64_t c) {
  return EmitConv(g, x, Tensor<float>(Shape{1, c, 1, 1}, 1.0f), nullptr);
}

// y * weight[c] + bias[c].
std::string EmitChannelAffine(OnnxGraph& g, const std::string& y, const Tensor<float>& weight,
                              const Tensor<float>& bias) {
  const int64_t c = weight.numel();
  const std::string scaled = g.Node("Mul", {y, g.Constant(Values(weight), PerChannel(c))});
  return g.Node("Add", {scaled, g.Constant(Values(bias), PerChannel(c))});
}

// ChannelLayerNorm (layers/norm_layers.h): per pixel over channels, biased variance, eps inside
// the square root, then the per-channel affine.
std::string EmitChannelLayerNorm(OnnxGraph& g, const std::string& x, const Params& p) {
  const Tensor<float>& weight = Get(p, "norm.weight", "LayerNorm");
  const int64_t c = weight.numel();
  const std::string d = g.Node("Sub", {x, ToChannels(g, ChannelMean(g, x, c), c)});
  const std::string var = ChannelMean(g, g.Node("Mul", {d, d}), c);
  const std::string r = g.Node("Pow", {g.Node("Add", {var, g.Scalar(kNormEps)}), g.Scalar(-0.5f)});
  return EmitChannelAffine(g, g.Node("Mul", {d, r}), weight, Get(p, "norm.bias", "LayerNorm"));
}

// GroupNorm with one group (layers/subnets.h: GN before every ReLU): per image over C x h x w.
// The spatial mean is a GlobalAveragePool, the channel mean a 1x1 Conv; the 1 x 1 x 1 x 1
// statistics are copied to 1 x C x 1 x 1, which the importer broadcasts.
std::string EmitGroupNormRelu(OnnxGraph& g, const std::string& x, const Params& p,
                              const std::string& name) {
  const Tensor<float>& weight = Get(p, name + ".weight", "GroupNorm");
  const int64_t c = weight.numel();
  auto mean = [&](const std::string& v) {
    return ToChannels(g, ChannelMean(g, g.Node("GlobalAveragePool", {v}), c), c);
  };
  const std::string d = g.Node("Sub", {x, mean(x)});
  const std::string var = mean(g.Node("Mul", {d, d}));
  const std::string r = g.Node("Pow", {g.Node("Add", {var, g.Scalar(kNormEps)}), g.Scalar(-0.5f)});
  const std::string y =
      EmitChannelAffine(g, g.Node("Mul", {d, r}), weight, Get(p, name + ".bias", "GroupNorm"));
  return g.Node("Relu", {y});
}

std::string SliceChannels(OnnxGraph& g, const std::string& x, int64_t begin, int64_t end) {
  return g.Node("Slice", {x, g.Int64s({begin}), g.Int64s({end}), g.Int64s({1})});
}

}  // namespace flowclas::export_onnx
