#ifndef FLOWCLAS_EXPORT_ONNX_EXPORT_H_
#define FLOWCLAS_EXPORT_ONNX_EXPORT_H_

// ONNX export of FlowCLAS's scoring path after the encoder, for OpenCV DNN (checked here, 4.6)
// and other ONNX runtimes (ONNX Runtime, TensorRT: not tested here).
//
//   input  features        1 x C x h x w   the encoder's features of the padded image
//   output score           1 x 1 x H x W   the anomaly score at the padded image's size
//   output log_likelihood  1 x 1 x h x w   log p_Z per feature cell
//
//   onnx::ModelProto m = ScoringModel(model, {.feature_height = 32, .feature_width = 64,
//                                             .image_height = 256, .image_width = 512});
//   WriteOnnx(m, "model.onnx");
//
// The graph is the model's own AnomalyScore / LogLikelihood (layers/flowclas_model.h): the input
// LayerNorm (if the model has one), the flow's L blocks (Actnorm, Permutation, AffineCoupling
// with its subnet; their log-det for the density formula), the Gaussian base's per-dimension
// log-density, the score formula and the bilinear upsampling
// (half-pixel, as align_corners = false). Shapes are fixed at export: one image size per file.
//
// Only ops that OpenCV 4.6's ONNX importer runs are used (opset 11): the normalisations are
// decomposed — a mean over channels is a 1x1 Conv with weights 1/C, brought back to C channels by
// a 1x1 Conv of ones (the importer cannot broadcast a Sub over channels), the spatial mean of
// GroupNorm a GlobalAveragePool — and the permutation is a 1x1 Conv with a 0/1 matrix (exact).
// Each layer kind has one function in onnx_export.cc that maps it to nodes. The encoder can be
// chained in front (ChainEncoder) or left out, its features then being the graph's input.

#include <onnx/onnx_pb.h>  // ONNX_API, then onnx-ml.pb.h (ONNX_ML)

#include <cstdint>
#include <string>
#include <vector>

#include "layers/flowclas_model.h"

namespace flowclas::export_onnx {

struct ScoringModelOptions {
  int64_t feature_height = 0, feature_width = 0;  // h x w of the features input
  int64_t image_height = 0, image_width = 0;      // H x W of the score (the padded image)
  ScoreFormula formula = ScoreFormula::kOfficial;
};

// Throws std::invalid_argument on non-positive sizes or a model this exporter cannot map.
onnx::ModelProto ScoringModel(const FlowClasModel<float>& model,
                              const ScoringModelOptions& options);

// An ONNX encoder to chain in front (an OpenCV DNN encoder of encoders/descriptions/, whose model
// files are ONNX already): its output `tap` is the features, and its input is normalised per
// channel as pixel * scale[c] + offset[c] (encoders/onnx_encoder.h), in the encoder's channel
// order.
struct EncoderGraph {
  onnx::ModelProto model;
  std::string tap;
  std::vector<float> scale, offset;  // 3 each
};

// `scoring` (from ScoringModel) with `encoder` in front, as one graph:
//   input  image           1 x 3 x H x W   the padded image's pixel values (0..255, float) in
//                                          the encoder's channel order, not normalised
//   outputs                                those of `scoring`
// The encoder's nodes are kept as they are (its other outputs dropped, its shape annotations
// cleared, since the image size is the export's); a normalisation (Mul, Add) feeds its input.
// Encoders of opset 10 are raised to 11 when all their ops mean the same in both but Clip, which
// is rewritten with Relu (OpenCV 4.6 reads only opset-10 Clip); anything else throws.
onnx::ModelProto ChainEncoder(const EncoderGraph& encoder, const onnx::ModelProto& scoring,
                              int64_t image_height, int64_t image_width);

// Serialises `m` (protobuf) and writes it atomically; throws naming the path on failure.
void WriteOnnx(const onnx::ModelProto& m, const std::string& path);

}  // namespace flowclas::export_onnx

#endif  // FLOWCLAS_EXPORT_ONNX_EXPORT_H_
