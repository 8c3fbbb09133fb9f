#ifndef FLOWCLAS_EXPORT_ONNX_OPS_H_
#define FLOWCLAS_EXPORT_ONNX_OPS_H_

// The building blocks the layers' ONNX mappings share (export/flow_layer_export.h): a module's
// parameters by name, constants from tensors, convolutions, the channel means and norms that
// OpenCV 4.6's importer runs (it cannot broadcast a Sub over channels: a mean over channels is a
// 1x1 Conv with weights 1/C, brought back to C channels by a 1x1 Conv of ones), channel slices.

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "export/onnx_graph.h"
#include "layers/module.h"

namespace flowclas::export_onnx {

// The eps of the model's norms: ChannelLayerNormLayer's default (layers/flowclas_model.cc) and the
// subnets' GroupNorm (layers/subnets.cc). A mismatch shows in tests/export/onnx_export_test.cc.
constexpr double kNormEps = 1e-5;

using Params = std::map<std::string, const Tensor<float>*>;

// Every parameter of `m` by its dotted name ("subnet.c1.weight").
Params ParamsOf(const Module<float>& m);
// The parameter `name`; throws std::invalid_argument naming `who` when it is missing.
const Tensor<float>& Get(const Params& p, const std::string& name, const std::string& who);
std::vector<float> Values(const Tensor<float>& t);
template <typename F>
std::vector<float> Map(const Tensor<float>& t, F f) {
  std::vector<float> v = Values(t);
  for (float& x : v) x = f(x);
  return v;
}
// {1, c, 1, 1}: a per-channel constant's dims.
std::vector<int64_t> PerChannel(int64_t c);

// A k x k 'same' convolution (layers/conv2d_layer.h) of weight O x I x k x k; bias may be null.
std::string EmitConv(OnnxGraph& g, const std::string& x, const Tensor<float>& weight,
                     const Tensor<float>* bias);
// 1x1 Conv C -> 1 with weights 1/C: the mean over channels, 1 x 1 x h x w.
std::string ChannelMean(OnnxGraph& g, const std::string& x, int64_t c);
// 1x1 Conv 1 -> C with weights 1: a one-channel map copied to C channels.
std::string ToChannels(OnnxGraph& g, const std::string& x, int64_t c);
// The sum over channels of a C-channel map, 1 x 1 x h x w (a log-det map from per-channel terms).
std::string ChannelSum(OnnxGraph& g, const std::string& x, int64_t c);
// y * weight[c] + bias[c].
std::string EmitChannelAffine(OnnxGraph& g, const std::string& y, const Tensor<float>& weight,
                              const Tensor<float>& bias);
// ChannelLayerNorm (layers/norm_layers.h) with the parameters norm.weight, norm.bias of `p`.
std::string EmitChannelLayerNorm(OnnxGraph& g, const std::string& x, const Params& p);
// GroupNorm with one group then ReLU, parameters `name`.weight / .bias of `p`.
std::string EmitGroupNormRelu(OnnxGraph& g, const std::string& x, const Params& p,
                              const std::string& name);
// Channels [begin, end) of x.
std::string SliceChannels(OnnxGraph& g, const std::string& x, int64_t begin, int64_t end);

}  // namespace flowclas::export_onnx

#endif  // FLOWCLAS_EXPORT_ONNX_OPS_H_
