#ifndef FLOWCLAS_MODEL_IO_OFFICIAL_CHECKPOINT_H_
#define FLOWCLAS_MODEL_IO_OFFICIAL_CHECKPOINT_H_

// The released FlowCLAS models (best_cityscapes.ckpt, best_allo.ckpt), loaded natively.
//
//   if (IsTorchCheckpoint(path)) model = ModelFromOfficialCheckpoint(path);
//
// They are PyTorch Lightning files (torch.save zip, read by graph/tensor_file.h) whose
// "state_dict" holds the official FlowCLASModel (TRAILab/FlowCLAS at e451e6c) under "model.",
// FrEIA's names inside the flow. The key map, official -> ours (l = block, m = 3 l):
//
//   model.norms.0.{weight,bias}                  norm.{weight,bias}            LayerNorm over C
//   model.flow_blocks.0.module_list.<m>.loc      flow.<l>.actnorm.b            [1, C, 1, 1]
//     .<m>.log_scale                             flow.<l>.actnorm.log_s        y = (x - b) e^-log_s
//     .<m>.is_initialized                        flow.<l>.actnorm.initialised  (must be true)
//     .<m+1>.perm                                flow.<l>.permute.perm         y = x[:, perm]
//     .<m+1>.perm_inv                            (checked: the inverse of perm)
//     .<m+2>.subnet.{gn1,conv1,gn2,conv2,gn3,conv3,conv_out}
//                                                flow.<l>.coupling.subnet.{n1,c1,n2,c2,n3,c3,out}
//   model.base_dists.0.{mu,log_scale}  [C]       base.{mu,log_sigma}           [1, C, 1, 1]
//   model.base_dists.0.log_normalizer            (checked: -C/2 log 2 pi; we compute it)
//   model.proj_heads.0.{weight,bias}             proj.conv.{weight,bias}
//   model.seg_heads.0.{0,1,3}                    seg.{conv1,bn,conv2}
//   prev_loss, image_threshold.value, pixel_threshold.value    the Lightning module's own, unused
//
// The architecture comes from the shapes: C from the LayerNorm, L from the flow's module count,
// C' from the projection head, K from the segmentation head (none in the ALLO model); the rest is
// what the official code hard-codes — AffineCouplingOneSided with clamp 2 and TANH (our
// clamp_kind "tanh"), the residual subnet with hidden ratio 1 (subnet_type: residual in both
// released configurations). A checkpoint with FrEIA's other subnet ("simple") or an odd C (FrEIA
// splits round(C/2), which is not always our C - C/2) is refused, naming why.
//
// Loading is strict like load_state_dict(strict=True): one TensorFileError names the file and
// lists every missing key, every shape that disagrees with the inferred architecture and every
// unexpected key; an uninitialised Actnorm, a permutation that is not one (or a perm_inv that is
// not its inverse) and a wrong log_normalizer are errors naming the key. The encoder is not in
// the file: scoring needs the encoder spec as well (dinov2:vitl14:...,rein=... for the paper's).
//
// A state dict kept in bf16 or fp16 (a model trained or saved in half precision) loads as its
// float32 twin would: widening is exact, so the two score bit for bit the same. log_normalizer,
// the one value checked against a formula, is checked at the precision it was computed in: within
// the error bound of computing -C/2 log 2 pi in its dtype (in float32 when the dtype is finer), or
// in bf16 / fp16 when a float32 value holds no more bits than one (a half-type model cast back).
// So -31.25 passes for C = 34 (-31.2439) stored as bf16 or as float32, while a float32 value
// 1e-5 relative off does not.
//
// A file in PyTorch's legacy serialization is refused naming it (graph/tensor_file.h).

#include <memory>
#include <string>

#include "graph/tensor_file.h"
#include "layers/flowclas_model.h"

namespace flowclas::model_io {

// True when the file starts as a torch.save file, i.e. not one of our archives: the zip format,
// or the legacy one, which ModelFromOfficialCheckpoint refuses naming it.
bool IsTorchCheckpoint(const std::string& path);

// The architecture the official state dict (a TensorFile opened at root "state_dict") describes.
FlowClasModelOptions OfficialArchitecture(const TensorFile& state_dict);

// Opens the Lightning file, builds the model its shapes describe and loads every entry; the model
// is in evaluation mode. Throws TensorFileError naming the file.
std::unique_ptr<FlowClasModel<float>> ModelFromOfficialCheckpoint(const std::string& path);

}  // namespace flowclas::model_io

#endif  // FLOWCLAS_MODEL_IO_OFFICIAL_CHECKPOINT_H_
