#include "export/flow_layer_export.h"

#include "export/onnx_ops.h"
#include "graph/ops/lu_weight.h"
#include "layers/invconv.h"

namespace flowclas::export_onnx {

// InvConv (layers/invconv.h): y = W^T x at every pixel, W = P L U, a 1x1 Conv of kernel W^T.
// W is built in double from the float parameters and rounded once, as Glow casts its float64 W;
// the log-det is the constant sum_c log_s_c.
EmittedFlowLayer EmitInvConv(OnnxGraph& g, const std::string& x,
                             const FlowLayer<float>& flow_layer) {
  const auto& layer = dynamic_cast<const InvConv<float>&>(flow_layer);
  const Params p = ParamsOf(layer);
  const Tensor<double> log_s = Cast<double>(Get(p, "log_s", "InvConv"));
  const Tensor<double> w =
      LuWeight(Cast<double>(Get(p, "l", "InvConv")), Cast<double>(Get(p, "u", "InvConv")), log_s,
               layer.fixed_factors());
  const int64_t c = w.dim(0);
  auto kernel = Tensor<float>::Uninitialized(Shape{c, c, 1, 1});
  for (int64_t o = 0; o < c; ++o)
    for (int64_t i = 0; i < c; ++i) kernel[o * c + i] = static_cast<float>(w[i * c + o]);
  EmittedFlowLayer out;
  out.y = EmitConv(g, x, kernel, nullptr);
  for (int64_t k = 0; k < c; ++k) out.logdet_constant += log_s[k];
  return out;
}

}  // namespace flowclas::export_onnx
