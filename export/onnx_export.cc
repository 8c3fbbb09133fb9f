#include "export/onnx_export.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <stdexcept>
#include <vector>

#include "export/flow_layer_export.h"
#include "export/onnx_graph.h"
#include "export/onnx_ops.h"
#include "graph/atomic_file.h"

namespace flowclas::export_onnx {
namespace {

// 11: the opset of the OpenCV DNN encoders (encoders/descriptions/*.json) the graph can be chained
// to.
constexpr int kOpset = 11;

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
  const int64_t c = model.options().flow.channels;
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
  // The flow's log-det per pixel (for the density formula): a constant part (Actnorm's) and
  // the maps of the layers whose log-det depends on the input.
  double constant_logdet = 0;
  std::vector<std::string> logdet_maps;
  const Flow<float>& flow = model.flow();
  for (size_t i = 0; i < flow.num_layers(); ++i) {
    const FlowLayerEmitter emit = FindFlowLayerEmitter(flow.layer_type(i));
    if (!emit)
      throw std::invalid_argument(
          "ONNX export: flow layer " + std::to_string(i) + " (" +
          (flow.layer_type(i).empty() ? flow.layer(i).Name() : flow.layer_type(i)) +
          ") is not exportable: it has no ONNX mapping (export/flow_layer_export.h)");
    const EmittedFlowLayer out = emit(g, h, flow.layer(i));
    h = out.y;
    constant_logdet += out.logdet_constant;
    if (!out.logdet_map.empty()) logdet_maps.push_back(out.logdet_map);
  }
  const std::string mean = EmitMeanLogDensity(g, h, ParamsOf(model.base()));
  const float half_log_2pi = static_cast<float>(0.5 * std::log(2.0 * M_PI));
  std::string log_mean = g.Node("Add", {mean, g.Scalar(-half_log_2pi)});  // the paper's
  if (o.formula == ScoreFormula::kDensity) {
    log_mean = g.Node(
        "Add", {log_mean, g.Scalar(static_cast<float>(constant_logdet / static_cast<double>(c)))});
    for (const std::string& ld : logdet_maps)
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
