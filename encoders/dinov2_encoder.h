#ifndef FLOWCLAS_ENCODERS_DINOV2_ENCODER_H_
#define FLOWCLAS_ENCODERS_DINOV2_ENCODER_H_

// Dinov2Encoder: the paper's frozen encoder (DINOv2 ViT/14, optionally with Rein) behind the
// Encoder interface, run natively on the graph's kernels (dinov2_vit.h). Spec strings
// (encoder_factory.h):
//
//   dinov2:vitl14:dinov2_vitl14_pretrain.pth,rein=rein_dinov2l_city.pth    FlowCLAS's encoder
//   dinov2:vits14:model.safetensors,tap=last_block_norm                    plain DINOv2 features
//   dinov2:vitb14_reg:dinov2_vitb14_reg4_pretrain.pth,tap=block=9
//   dinov2:custom:tiny.pth,heads=2                                         sizes from the file
//
// MODEL is a VitConfig preset (vits14, vitb14, vitl14, each also _reg) or "custom" (width, depth,
// MLP width and registers read from the weights' shapes; heads= required; interpolate=offset|size
// picks the resampling mode, default offset without registers, size with). Options:
//   rein=PATH   a Rein checkpoint: an mmsegmentation file (state_dict, backbone.reins.*) or a
//               bare LoRAReins state dict
//   tap=TAP     last_block | last_block_norm | block=<l>   (default: last_block with Rein — the
//               tap FlowCLAS trains on — else last_block_norm)
//
// Images (RGB CV_8UC3) are padded to multiples of 14 as encoder.h describes (black pixels, the
// labels' padding void), scaled x / 255 and normalised with ImageNet's mean (0.485, 0.456, 0.406)
// and std (0.229, 0.224, 0.225). Output: B x D x H'/14 x W'/14 (D = 1024 for ViT-L, which is
// FlowCLAS's C for the cityscapes preset). The weights are read once at construction (the files
// are memory-mapped and released); Encode() is thread-safe (no state).

#include <memory>
#include <string>

#include "encoders/dinov2_vit.h"
#include "encoders/encoder.h"

namespace flowclas::encoders {

struct Dinov2EncoderOptions {
  std::string model = "vitl14";  // a VitConfig preset or "custom"
  std::string weights;           // .pth or .safetensors, either naming
  std::string rein;              // optional Rein checkpoint
  std::string tap;               // "" = the default above
  int heads = 0;                 // custom only
  std::string interpolate;       // custom only: "offset", "size" or "" (by registers)
};

// The VitConfig of a weight file: width, depth, MLP width and registers from its shapes.
VitConfig InferVitConfig(const TensorFile& weights, int heads, const std::string& interpolate);

class Dinov2Encoder : public Encoder {
 public:
  explicit Dinov2Encoder(const Dinov2EncoderOptions& options);

  Tensor<float> Encode(const std::vector<cv::Mat>& images) const override;
  int channels() const override { return vit_->config().embed_dim; }
  int stride() const override { return vit_->config().patch; }
  int input_multiple() const override { return vit_->config().patch; }
  std::string name() const override { return name_; }

  // The normalised, padded batch the ViT sees (B x 3 x H' x W').
  Tensor<float> Preprocess(const std::vector<cv::Mat>& images) const;
  const Dinov2Vit<float>& vit() const { return *vit_; }
  const VitTap& tap() const { return tap_; }

 private:
  std::unique_ptr<Dinov2Vit<float>> vit_;
  VitTap tap_;
  std::string name_;
};

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_DINOV2_ENCODER_H_
