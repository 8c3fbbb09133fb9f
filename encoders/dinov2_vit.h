#ifndef FLOWCLAS_ENCODERS_DINOV2_VIT_H_
#define FLOWCLAS_ENCODERS_DINOV2_VIT_H_

// Dinov2Vit<S>: the DINOv2 vision transformer (ViT-S/14, B/14, L/14, with or without registers)
// with optional Rein (LoRAReins) updates after every block — the frozen encoder of the FlowCLAS
// paper. Inference only: plain kernels on Tensor<S>, no tape, nothing kept between blocks.
// Every computation follows ../shared/docs/dinov2-rein.md; in short, for an input of
// B x 3 x H x W (normalised, H and W multiples of 14; h = H/14, w = W/14, n = h w patches):
//
//   t   = [cls; P W_pe^T + b_pe] + pos          P: the n 14x14x3 patches, row-major over the grid
//         pos = [pos_0; resample(pos_grid, h, w)]   (pos_embed_resample.h; as is when the grid
//                                                    and a square input match it)
//   t   = [t_0; registers; t_1..n]               register models only
//   per block l (pre-norm, LayerNorm eps 1e-6):
//     t = t + gamma1 * Proj(Attn(LN1(t)))        Attn: qkv = x W_qkv^T + b, heads of D/heads
//                                                channels, softmax(q k^T / sqrt(d_h)) v
//     t = t + gamma2 * FC2(GELU(FC1(LN2(t))))    GELU(x) = x/2 (1 + erf(x / sqrt 2)), exact
//     Rein_l (when loaded), on the patch tokens f (class token unchanged):
//       tokens = A_l B_l (T x D);  attn = softmax_T(f tokens^T / sqrt D)
//       f = f + scale * delta_f(attn[:, 1:] token2feat(tokens[1:]) + f)
//   output: the patch tokens of the tapped block (optionally after the final LayerNorm),
//           reshaped to B x D x h x w (token t -> row t / w, column t % w).
//
//   const TensorFile weights = TensorFile::Open("dinov2_vitl14_pretrain.pth");
//   Dinov2Vit<float> vit(VitConfig::Preset("vitl14"), weights);
//   vit.LoadRein(TensorFile::Open("rein_dinov2l_city.pth", {"state_dict", "backbone.reins."}));
//   Tensor<float> f = vit.Forward(x, VitTap::LastBlock());   // FlowCLAS's tap
//
// Weights load strictly (every key used, every shape checked, see graph/tensor_file.h), from the
// authors' naming or the Hugging Face conversion (q, k, v as three matrices), detected from the
// keys. The per-block Rein tokens A_l B_l and token2feat(tokens[1:]) are computed once at load.
//
// Cost: the linear layers and both attention products are GEMMs on graph/ops/gemm.h's backend;
// attention runs one (head, block of 256 queries) at a time on each thread, so the scores of one
// head are never held for all queries at once: peak memory is the weights, a few n x 4D
// activations and 256 x n scores per thread. The LayerNorms are graph/ops' LayerNormRows
// (graph/ops/norm_layers.h). The softmax is the ViT's own, with Eigen's vectorised exp: the n x n
// scores of every head are the one place where exp's cost shows, and graph/ops' Softmax, which
// takes exp one entry at a time and sums in double in order, makes the forward 1.7 times as long.

#include <memory>
#include <string>
#include <vector>

#include "graph/tensor.h"
#include "graph/tensor_file.h"

namespace flowclas::encoders {

struct VitConfig {
  int embed_dim = 384;    // D
  int depth = 12;         // blocks
  int heads = 6;          // D / 64 for the released models
  int mlp_hidden = 1536;  // 4 D
  int registers = 0;      // 0 or 4
  int patch = 14;
  // Position-embedding resampling (pos_embed_resample.h): DINOv2's interpolate_offset and
  // interpolate_antialias. The original models: 0.1 / false; the hub's _reg models: 0 / true.
  double interpolate_offset = 0.1;
  bool interpolate_antialias = false;

  // "vits14", "vitb14", "vitl14", and each with "_reg" (4 registers, offset 0, antialias).
  // Throws listing the known names.
  static VitConfig Preset(const std::string& name);
  std::string ToString() const;
};

// Which tokens Forward() returns.
struct VitTap {
  int block = -1;     // block index (after its Rein update); -1: the last block
  bool norm = false;  // apply the final LayerNorm (DINOv2's own feature output)
  static VitTap LastBlock() { return {-1, false}; }
  static VitTap LastBlockNorm() { return {-1, true}; }
  static VitTap Block(int l) { return {l, false}; }
  // "last_block", "last_block_norm" or "block=<l>" / "block<l>"; throws on anything else.
  static VitTap Parse(const std::string& text);
};

template <typename S>
class Dinov2Vit {
 public:
  // Loads the ViT from a state dict in either naming. Throws TensorFileError listing every
  // missing, unexpected or mis-shaped key.
  Dinov2Vit(const VitConfig& config, const TensorFile& weights);
  // Adds Rein after every block from LoRAReins' keys (learnable_tokens_a, learnable_tokens_b,
  // scale, mlp_token2feat.*, mlp_delta_f.*, and the unused transform.* / merge.*), prefix
  // already stripped. Refused for register models.
  void LoadRein(const TensorFile& rein);

  const VitConfig& config() const { return config_; }
  bool has_rein() const { return !rein_.empty(); }
  int pretrain_grid() const { return grid_; }

  // x: B x 3 x H x W, normalised; H, W multiples of the patch size. Returns B x D x H/14 x W/14.
  Tensor<S> Forward(const Tensor<S>& x, const VitTap& tap = VitTap::LastBlockNorm()) const;

 private:
  struct Block {
    Tensor<S> norm1_w, norm1_b, qkv_w, qkv_b, proj_w, proj_b, ls1, norm2_w, norm2_b, fc1_w, fc1_b,
        fc2_w, fc2_b, ls2;
  };
  struct ReinLayer {
    Tensor<S> tokens;  // T x D: A_l B_l
    Tensor<S> values;  // (T-1) x D: token2feat(tokens[1:])
  };
  void RunBlock(const Block& b, S* t, int64_t n, S* scratch) const;
  void RunRein(int l, S* f, int64_t n, S* scratch) const;

  VitConfig config_;
  int grid_ = 0;  // M: pos_embed holds 1 + M*M vectors
  Tensor<S> cls_, pos_, registers_, patch_w_, patch_b_, norm_w_, norm_b_;
  std::vector<Block> blocks_;
  std::vector<ReinLayer> rein_;
  Tensor<S> delta_w_, delta_b_;
  S rein_scale_ = S(0);
};

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_DINOV2_VIT_H_
