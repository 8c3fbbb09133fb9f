#include "export/onnx_export.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <vector>

#include "export/onnx_graph.h"
#include "graph/atomic_file.h"
#include "layers/actnorm.h"
#include "layers/affine_coupling.h"
#include "layers/permutation.h"

namespace flowclas::export_onnx {
namespace {

// The eps of the model's norms: ChannelLayerNormLayer's default (layers/flowclas_model.cc) and the
// subnets' GroupNorm (layers/subnets.cc). A mismatch shows in tests/export/onnx_export_test.cc.
constexpr double kNormEps = 1e-5;
// 11: the opset of the OpenCV DNN encoders (encoders/descriptions/*.json) the graph can be chained
// to.
constexpr int kOpset = 11;

using Params = std::map<std::string, const Tensor<float>*>;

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

template <typename F>
std::vector<float> Map(const Tensor<float>& t, F f) {
  std::vector<float> v = Values(t);
  for (float& x : v) x = f(x);
  return v;
}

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

std::string SliceChannels(OnnxGraph& g, const std::string& x, int64_t begin, int64_t end) {
  return g.Node("Slice", {x, g.Int64s({begin}), g.Int64s({end}), g.Int64s({1})});
}

// Actnorm (layers/actnorm.h): y = (x - b) * exp(-log_s).
std::string EmitActnorm(OnnxGraph& g, const std::string& x, const Actnorm<float>& layer) {
  const Params p = ParamsOf(layer);
  const Tensor<float>& b = Get(p, "b", "Actnorm");
  const int64_t c = b.numel();
  const std::string centred =
      g.Node("Add", {x, g.Constant(Map(b, [](float v) { return -v; }), PerChannel(c))});
  return g.Node(
      "Mul",
      {centred, g.Constant(Map(Get(p, "log_s", "Actnorm"), [](float v) { return std::exp(-v); }),
                           PerChannel(c))});
}

// Permutation (layers/permutation.h): y[:, c] = x[:, perm[c]], a 1x1 Conv with a 0/1 matrix.
std::string EmitPermutation(OnnxGraph& g, const std::string& x, const Permutation<float>& layer) {
  const std::vector<int64_t>& perm = layer.permutation();
  const int64_t c = static_cast<int64_t>(perm.size());
  Tensor<float> w(Shape{c, c, 1, 1}, 0.0f);
  for (int64_t i = 0; i < c; ++i) w.data()[i * c + perm[i]] = 1.0f;
  return EmitConv(g, x, w, nullptr);
}

// AffineCoupling (layers/affine_coupling.h): y = [x1, x2 exp(s) + t], s = clamp tanh(s_raw)
// (or clamp tanh(s_raw / clamp)), (s_raw, t) = subnet(x1).
// `s_sum` receives sum_c s, the layer's log-det per pixel (1 x 1 x h x w).
std::string EmitAffineCoupling(OnnxGraph& g, const std::string& x,
                               const AffineCoupling<float>& layer, int64_t c,
                               const FlowOptions& flow, std::string* s_sum) {
  const Params p = ParamsOf(layer);
  const int64_t c1 = c - c / 2, c2 = c / 2;
  const std::string x1 = SliceChannels(g, x, 0, c1), x2 = SliceChannels(g, x, c1, c);
  const std::string a = flow.subnet == SubnetKind::kResidual ? EmitResidualSubnet(g, x1, p)
                                                             : EmitSimpleSubnet(g, x1, p);
  std::string r = SliceChannels(g, a, 0, c2);
  const std::string t = SliceChannels(g, a, c2, 2 * c2);
  const float clamp = static_cast<float>(flow.coupling.clamp);
  if (flow.coupling.clamp_kind == SoftClampKind::kTanhScaled)
    r = g.Node("Mul", {r, g.Scalar(1.0f / clamp)});
  const std::string s = g.Node("Mul", {g.Node("Tanh", {r}), g.Scalar(clamp)});
  const std::string y2 = g.Node("Add", {g.Node("Mul", {x2, g.Node("Exp", {s})}), t});
  *s_sum = EmitConv(g, s, Tensor<float>(Shape{1, c2, 1, 1}, 1.0f), nullptr);
  onnx::NodeProto* n;
  const std::string y = g.Node("Concat", {x1, y2}, &n);
  OnnxGraph::SetInt(n, "axis", 1);
  return y;
}

// GaussianBase (layers/gaussian_base.h): mean_c(-u^2/2 - log sigma_c), u = (z - mu) / sigma,
// without the 2 pi constant; 1 x 1 x h x w.
std::string EmitMeanLogDensity(OnnxGraph& g, const std::string& z, const Params& base) {
  const Tensor<float>& mu = Get(base, "mu", "GaussianBase");
  const Tensor<float>& log_sigma = Get(base, "log_sigma", "GaussianBase");
  const int64_t c = mu.numel();
  const std::string centred =
      g.Node("Add", {z, g.Constant(Map(mu, [](float v) { return -v; }), PerChannel(c))});
  const std::string u = g.Node(
      "Mul",
      {centred, g.Constant(Map(log_sigma, [](float v) { return std::exp(-v); }), PerChannel(c))});
  const std::string half_u2 = g.Node("Mul", {g.Node("Mul", {u, u}), g.Scalar(-0.5f)});
  const std::string per_dim = g.Node(
      "Add", {half_u2, g.Constant(Map(log_sigma, [](float v) { return -v; }), PerChannel(c))});
  return ChannelMean(g, per_dim, c);
}

// Bilinear, align_corners = false (graph/ops/resize.h) to H x W.
std::string EmitUpsample(OnnxGraph& g, const std::string& x, int64_t height, int64_t width) {
  onnx::NodeProto* n;
  // Opset 11 asks for roi and scales even when sizes are given: empty tensors.
  const std::string y = g.Node(
      "Resize", {x, g.Constant({}, {0}), g.Constant({}, {0}), g.Int64s({1, 1, height, width})}, &n);
  OnnxGraph::SetString(n, "mode", "linear");
  OnnxGraph::SetString(n, "coordinate_transformation_mode", "half_pixel");
  return y;
}

// 1 - v.
std::string OneMinus(OnnxGraph& g, const std::string& v) {
  return g.Node("Add", {g.Node("Mul", {v, g.Scalar(-1.0f)}), g.Scalar(1.0f)});
}

// Clip(x, lo, hi) from Relu and scalar Add / Mul; its last node writes `out`. u = lo +
// Relu(x - lo) (at least lo), y = hi - Relu(hi - u) (at most hi); an infinite bound drops its
// half. OpenCV 4.6 imports Clip only with opset-10 attributes, which the opset-11 checker refuses;
// an encoder's Clip is usually ReLU6 (lo = 0, where the first half is exact, the second within an
// ulp of hi).
void EmitClip(OnnxGraph& g, const std::string& x, float lo, float hi, const std::string& out) {
  std::string y = x;
  if (std::isfinite(lo))
    y = g.Node("Add", {g.Node("Relu", {g.Node("Add", {y, g.Scalar(-lo)})}), g.Scalar(lo)});
  if (std::isfinite(hi)) {
    const std::string below =
        g.Node("Relu", {g.Node("Add", {g.Node("Mul", {y, g.Scalar(-1.0f)}), g.Scalar(hi)})});
    y = g.Node("Add", {g.Node("Mul", {below, g.Scalar(-1.0f)}), g.Scalar(hi)});
  }
  onnx::NodeProto* last;
  g.Node("Identity", {y}, &last);
  last->set_output(0, out);
}

// Raises an opset-10 graph to opset 11: among the ops encoders use here only Clip changed, and it
// is rewritten (EmitClip); nodes stay in their order.
void RaiseOpset10To11(onnx::GraphProto* graph) {
  static const std::set<std::string> kSame = {
      "Add",  "AveragePool", "BatchNormalization", "Concat", "Constant", "Conv", "Mul", "PRelu",
      "Relu", "MaxPool",     "GlobalAveragePool",  "Clip"};
  OnnxGraph g(graph, "flowclas_clip_");
  const std::vector<onnx::NodeProto> nodes(graph->node().begin(), graph->node().end());
  graph->clear_node();
  for (const onnx::NodeProto& n : nodes) {
    if (!kSame.count(n.op_type()))
      throw std::invalid_argument("ONNX export: the encoder's opset-10 op " + n.op_type() +
                                  " is not known to mean the same at opset 11; re-export the "
                                  "encoder at opset >= 11 or export without it");
    if (n.op_type() != "Clip") {
      *graph->add_node() = n;
      continue;
    }
    float lo = -std::numeric_limits<float>::infinity(), hi = std::numeric_limits<float>::infinity();
    for (const onnx::AttributeProto& a : n.attribute()) (a.name() == "min" ? lo : hi) = a.f();
    EmitClip(g, n.input(0), lo, hi, n.output(0));
  }
}

}  // namespace

onnx::ModelProto ScoringModel(const FlowClasModel<float>& model, const ScoringModelOptions& o) {
  if (o.feature_height <= 0 || o.feature_width <= 0 || o.image_height <= 0 || o.image_width <= 0)
    throw std::invalid_argument("ONNX export: feature and image sizes must be positive");
  const FlowOptions& flow = model.options().flow;
  const int64_t c = flow.channels;
  onnx::ModelProto m;
  m.set_ir_version(onnx::IR_VERSION);
  m.set_producer_name("flowclas-cpp");
  m.add_opset_import()->set_version(kOpset);
  onnx::GraphProto* graph_proto = m.mutable_graph();
  graph_proto->set_name("flowclas_scoring");
  OnnxGraph g(graph_proto);

  std::string h = g.Input("features", {1, c, o.feature_height, o.feature_width});
  if (model.options().input_norm == InputNorm::kLayerNorm)
    h = EmitChannelLayerNorm(g, h, ParamsOf(model));
  // The flow's log-det per pixel (for the density formula): Actnorm's is a constant, the
  // couplings' a map each; permutations have none.
  double constant_logdet = 0;
  std::vector<std::string> coupling_logdets;
  for (size_t i = 0; i < model.flow().num_layers(); ++i) {
    const FlowLayer<float>& layer = model.flow().layer(i);
    if (const auto* a = dynamic_cast<const Actnorm<float>*>(&layer)) {
      h = EmitActnorm(g, h, *a);
      for (float log_s : Values(Get(ParamsOf(*a), "log_s", "Actnorm"))) constant_logdet -= log_s;
    } else if (const auto* pm = dynamic_cast<const Permutation<float>*>(&layer)) {
      h = EmitPermutation(g, h, *pm);
    } else if (const auto* ac = dynamic_cast<const AffineCoupling<float>*>(&layer)) {
      coupling_logdets.emplace_back();
      h = EmitAffineCoupling(g, h, *ac, c, flow, &coupling_logdets.back());
    } else {
      throw std::invalid_argument("ONNX export: no mapping for flow layer " + layer.Name());
    }
  }
  const std::string mean = EmitMeanLogDensity(g, h, ParamsOf(model.base()));
  const float half_log_2pi = static_cast<float>(0.5 * std::log(2.0 * M_PI));
  std::string log_mean = g.Node("Add", {mean, g.Scalar(-half_log_2pi)});  // the paper's
  if (o.formula == ScoreFormula::kDensity) {
    log_mean = g.Node(
        "Add", {log_mean, g.Scalar(static_cast<float>(constant_logdet / static_cast<double>(c)))});
    for (const std::string& ld : coupling_logdets)
      log_mean =
          g.Node("Add", {log_mean, g.Node("Mul", {ld, g.Scalar(1.0f / static_cast<float>(c))})});
  }
  const std::string score =
      o.formula == ScoreFormula::kOfficial
          ? OneMinus(g, EmitUpsample(g, g.Node("Exp", {mean}), o.image_height, o.image_width))
          : OneMinus(g, g.Node("Exp", {EmitUpsample(g, log_mean, o.image_height, o.image_width)}));
  g.Output(score, "score", {1, 1, o.image_height, o.image_width});
  // log p_Z = C * mean - C/2 log(2 pi).
  const std::string ll = g.Node("Add", {g.Node("Mul", {mean, g.Scalar(static_cast<float>(c))}),
                                        g.Scalar(-static_cast<float>(c) * half_log_2pi)});
  g.Output(ll, "log_likelihood", {1, 1, o.feature_height, o.feature_width});
  return m;
}

onnx::ModelProto ChainEncoder(const EncoderGraph& encoder, const onnx::ModelProto& scoring,
                              int64_t image_height, int64_t image_width) {
  onnx::ModelProto m = encoder.model;
  int64_t opset = 0;
  for (const onnx::OperatorSetIdProto& o : m.opset_import())
    if (o.domain().empty() || o.domain() == "ai.onnx") opset = o.version();
  onnx::GraphProto* graph = m.mutable_graph();
  if (opset == 10)
    RaiseOpset10To11(graph);
  else if (opset < 10 || opset > 17)
    throw std::invalid_argument("ONNX export: encoder opset " + std::to_string(opset) +
                                " (chaining supports 10 to 17)");
  m.clear_opset_import();
  m.add_opset_import()->set_version(std::max<int64_t>(opset, kOpset));
  m.set_ir_version(std::max<int64_t>(m.ir_version(), scoring.ir_version()));

  // The encoder's image input (the first input that is not a weight) becomes a normalisation's
  // output; the graph's input is the raw image.
  std::set<std::string> weights;
  for (const onnx::TensorProto& t : graph->initializer()) weights.insert(t.name());
  std::string image_in;
  for (const onnx::ValueInfoProto& v : graph->input())
    if (!weights.count(v.name())) {
      image_in = v.name();
      break;
    }
  if (image_in.empty()) throw std::invalid_argument("ONNX export: the encoder has no image input");
  std::vector<onnx::ValueInfoProto> kept;
  for (const onnx::ValueInfoProto& v : graph->input())
    if (v.name() != image_in) kept.push_back(v);
  graph->clear_input();
  graph->clear_output();
  graph->clear_value_info();
  OnnxGraph g(graph, "flowclas_input_");
  const std::string image = g.Input("image", {1, 3, image_height, image_width});
  for (const onnx::ValueInfoProto& v : kept) *graph->add_input() = v;
  onnx::NodeProto* add;
  g.Node("Add",
         {g.Node("Mul", {image, g.Constant(encoder.scale, PerChannel(3))}),
          g.Constant(encoder.offset, PerChannel(3))},
         &add);
  add->set_output(0, image_in);
  // Nodes are in topological order: the normalisation's two (added last) go first.
  std::vector<onnx::NodeProto> nodes(graph->node().begin(), graph->node().end());
  std::rotate(nodes.begin(), nodes.end() - 2, nodes.end());
  graph->clear_node();
  for (onnx::NodeProto& n : nodes) *graph->add_node() = std::move(n);

  // The scoring graph, its features input wired to the tap; our names are "flowclas_*".
  for (const onnx::TensorProto& t : scoring.graph().initializer()) {
    if (weights.count(t.name()))
      throw std::invalid_argument("ONNX export: name " + t.name() + " is in both graphs");
    *graph->add_initializer() = t;
  }
  for (onnx::NodeProto n : scoring.graph().node()) {
    for (int i = 0; i < n.input_size(); ++i)
      if (n.input(i) == "features") n.set_input(i, encoder.tap);
    *graph->add_node() = std::move(n);
  }
  for (const onnx::ValueInfoProto& v : scoring.graph().output()) *graph->add_output() = v;
  graph->set_name("flowclas_encoder_scoring");
  m.set_producer_name(scoring.producer_name());
  return m;
}

void WriteOnnx(const onnx::ModelProto& m, const std::string& path) {
  std::string bytes;
  if (!m.SerializeToString(&bytes))
    throw std::runtime_error(path + ": could not serialise the ONNX model");
  WriteFileAtomically(path, bytes);
}

}  // namespace flowclas::export_onnx
