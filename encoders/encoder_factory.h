#ifndef FLOWCLAS_ENCODERS_ENCODER_FACTORY_H_
#define FLOWCLAS_ENCODERS_ENCODER_FACTORY_H_

// Opening an encoder from a spec string:  KIND[,key=value...][:ARG]
//
//   builtin                                   the weight-free stride-8 baseline (builtin_encoder.h)
//   onnx:PATH.json                            an ONNX backbone from its description
//   onnx,tap=feat_s16,model_dir=DIR:PATH.json ... with another tap / model folder
//   espnetv2_s2.0_cityscapes                  a committed description by name
//   espnetv2_s2.0_cityscapes,tap=feat_s16     (encoders/descriptions/<name>.json)
//   dinov2:vitl14:W.pth,rein=R.pth            DINOv2 ViT + Rein, native (dinov2_encoder.h)
//   dinov2:vits14:model.safetensors,tap=last_block_norm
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

std::unique_ptr<Encoder> OpenEncoder(const std::string& spec);

// Names of the committed descriptions (encoders/descriptions/*.json), sorted.
std::vector<std::string> CommittedEncoderNames();

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_ENCODER_FACTORY_H_
