#ifndef FLOWCLAS_ENCODERS_ENCODER_FACTORY_H_
#define FLOWCLAS_ENCODERS_ENCODER_FACTORY_H_

// OpenEncoder: an encoder from a spec string, KIND[,key=value...][:PATH][,key=value...].
//
//   builtin                    the weight-free stride-8 baseline (builtin_encoder.h)
//   onnx:DESC.json             an ONNX backbone from its description (onnx_encoder.h)
//   espnetv2_s2.0_cityscapes   a committed description by name (encoders/descriptions/<name>.json)
//   dinov2:MODEL:WEIGHTS       the DINOv2 ViT, optionally with Rein, native (dinov2_encoder.h)
//
// Options, before the path, after it or both (graph/spec_text.h parses every kind's the same way;
// an unknown one is an error naming those the kind takes):
//
//   builtin                    none (and no path)
//   onnx, committed names      tap=TAP, model_dir=DIR (where to look first for the model file)
//   dinov2                     rein=PATH, tap=TAP, heads=N, interpolate=offset|size
//
//   onnx,tap=feat_s16:my_encoder.json          espnetv2_s2.0_cityscapes,tap=feat_s16
//   dinov2:vitl14:W.pth,rein=R.pth             dinov2:vits14:model.safetensors,tap=last_block_norm
//
// The path ends at its first ',' (what follows are options), so it may not hold one.
//
//   std::unique_ptr<Encoder> enc = OpenEncoder("espnetv2_s2.0_cityscapes");
//
// Committed descriptions: espnetv2_s2.0_cityscapes, espnet_p2q8_cityscapes,
// mobilenet_v1_1.0_imagenet_preact, mobilenet_v1_0.75_imagenet (models in ../shared/data/encoders).

#include <memory>
#include <string>
#include <vector>

#include "encoders/encoder.h"

namespace flowclas::encoders {

// Throws std::runtime_error quoting the spec for a malformed one; the encoder's own errors for
// files it cannot use.
std::unique_ptr<Encoder> OpenEncoder(const std::string& spec);

// Names of the committed descriptions (encoders/descriptions/*.json), sorted.
std::vector<std::string> CommittedEncoderNames();

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_ENCODER_FACTORY_H_
