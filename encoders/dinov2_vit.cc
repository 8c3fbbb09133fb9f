#include "encoders/dinov2_vit.h"

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <map>
#include <stdexcept>
#include <unsupported/Eigen/SpecialFunctions>

#include "encoders/pos_embed_resample.h"
#include "graph/aligned_buffer.h"
#include "graph/ops/gemm.h"
#include "graph/ops/norm_layers.h"
#include "graph/parallel.h"

namespace flowclas::encoders {

namespace {

template <typename S>
using RowArray = Eigen::Map<Eigen::Array<S, 1, Eigen::Dynamic>>;
template <typename S>
using ConstRowArray = Eigen::Map<const Eigen::Array<S, 1, Eigen::Dynamic>>;

constexpr double kLayerNormEps = 1e-6;

// y = x W^T (x: n x in, W: out x in), then epilogue(r0, r1) on the rows each thread computed,
// while they are still warm.
template <typename S, typename Epilogue>
void Linear(const S* x, int64_t n, int64_t in, const Tensor<S>& w, int64_t out, S* y,
            const Epilogue& epilogue) {
  ParallelFor(
      n,
      [&](int64_t r0, int64_t r1) {
        Gemm(false, true, r1 - r0, out, in, x + r0 * in, in, w.data(), in, false, y + r0 * out,
             out);
        epilogue(r0, r1);
      },
      16);
}

template <typename S>
void AddBias(S* y, int64_t r0, int64_t r1, int64_t out, const Tensor<S>& b) {
  ConstRowArray<S> ba(b.data(), out);
  for (int64_t r = r0; r < r1; ++r) RowArray<S>(y + r * out, out) += ba;
}

// t += gamma * (y + b)
template <typename S>
void AddScaledResidual(S* t, const S* y, int64_t r0, int64_t r1, int64_t d, const Tensor<S>& b,
                       const Tensor<S>& gamma) {
  ConstRowArray<S> ba(b.data(), d), ga(gamma.data(), d);
  for (int64_t r = r0; r < r1; ++r)
    RowArray<S>(t + r * d, d) += ga * (ConstRowArray<S>(y + r * d, d) + ba);
}

// The unnormalised softmax of one row of d logits scaled by `scale`, in place:
// row = exp(scale (row - max)), and *sum = its sum (attention divides its d_h outputs by the sum,
// fewer divisions than the n scores). Eigen's exp takes a vector of entries at a time, which is
// why this is not graph/ops' Softmax (dinov2_vit.h).
template <typename S>
void SoftmaxRow(S* row, int64_t d, S scale, S* sum) {
  RowArray<S> a(row, d);
  const S mx = a.maxCoeff();
  a = ((a - mx) * scale).exp();
  *sum = a.sum();
}

}  // namespace

VitConfig VitConfig::Preset(const std::string& name) {
  std::string base = name;
  bool reg = false;
  if (base.size() > 4 && base.compare(base.size() - 4, 4, "_reg") == 0) {
    reg = true;
    base = base.substr(0, base.size() - 4);
  }
  VitConfig c;
  if (base == "vits14") {
    c.embed_dim = 384, c.depth = 12, c.heads = 6;
  } else if (base == "vitb14") {
    c.embed_dim = 768, c.depth = 12, c.heads = 12;
  } else if (base == "vitl14") {
    c.embed_dim = 1024, c.depth = 24, c.heads = 16;
  } else {
    throw std::invalid_argument("unknown DINOv2 model \"" + name +
                                "\" (vits14, vitb14, vitl14, each also with _reg)");
  }
  c.mlp_hidden = 4 * c.embed_dim;
  if (reg) {
    c.registers = 4;
    c.interpolate_offset = 0.0;
    c.interpolate_antialias = true;
  }
  return c;
}

std::string VitConfig::ToString() const {
  return "ViT D=" + std::to_string(embed_dim) + " depth=" + std::to_string(depth) +
         " heads=" + std::to_string(heads) + " mlp=" + std::to_string(mlp_hidden) +
         " registers=" + std::to_string(registers) + " patch=" + std::to_string(patch);
}

VitTap VitTap::Parse(const std::string& text) {
  if (text == "last_block") return LastBlock();
  if (text == "last_block_norm") return LastBlockNorm();
  std::string num;
  if (text.rfind("block=", 0) == 0)
    num = text.substr(6);
  else if (text.rfind("block", 0) == 0)
    num = text.substr(5);
  if (!num.empty() && std::all_of(num.begin(), num.end(), ::isdigit)) return Block(std::stoi(num));
  throw std::invalid_argument("unknown ViT tap \"" + text +
                              "\" (last_block, last_block_norm, block<l>)");
}

template <typename S>
Dinov2Vit<S>::Dinov2Vit(const VitConfig& config, const TensorFile& weights) : config_(config) {
  const int64_t d = config.embed_dim, hid = config.mlp_hidden, p = config.patch;
  if (d % config.heads != 0)
    throw std::invalid_argument(config.ToString() + ": width not divisible by the heads");
  const bool hf = weights.Has("embeddings.cls_token");
  StateDictReader r(weights);
  // The pretraining grid comes from pos_embed's length.
  const std::string pos_name = hf ? "embeddings.position_embeddings" : "pos_embed";
  if (weights.Has(pos_name)) {
    const TensorInfo& info = weights.Info(pos_name);
    const int64_t count = info.shape.size() == 3 ? info.shape[1] - 1 : -1;
    grid_ =
        static_cast<int>(std::lround(std::sqrt(static_cast<double>(std::max<int64_t>(count, 0)))));
    if (count <= 0 || static_cast<int64_t>(grid_) * grid_ != count)
      throw TensorFileError(weights.path() + ": " + pos_name + " of shape " + info.ShapeString() +
                            " is not 1 + M*M position vectors");
  }
  auto n = [&](const std::string& authors, const std::string& hugging) {
    return hf ? hugging : authors;
  };
  cls_ = r.Take<S>(n("cls_token", "embeddings.cls_token"), Shape{1, 1, d}).Reshaped(Shape{d});
  pos_ = r.Take<S>(pos_name, Shape{1, 1 + int64_t{grid_} * grid_, d})
             .Reshaped(Shape{1 + int64_t{grid_} * grid_, d});
  r.Take<S>(n("mask_token", "embeddings.mask_token"), Shape{1, d});  // unused at inference
  if (config.registers > 0)
    registers_ =
        r.Take<S>(n("register_tokens", "embeddings.register_tokens"), Shape{1, config.registers, d})
            .Reshaped(Shape{config.registers, d});
  patch_w_ =
      r.Take<S>(n("patch_embed.proj.weight", "embeddings.patch_embeddings.projection.weight"),
                Shape{d, 3, p, p})
          .Reshaped(Shape{d, 3 * p * p});
  patch_b_ = r.Take<S>(n("patch_embed.proj.bias", "embeddings.patch_embeddings.projection.bias"),
                       Shape{d});
  for (int l = 0; l < config.depth; ++l) {
    Block b;
    const std::string a = "blocks." + std::to_string(l) + ".";
    const std::string h = "encoder.layer." + std::to_string(l) + ".";
    b.norm1_w = r.Take<S>(n(a + "norm1.weight", h + "norm1.weight"), Shape{d});
    b.norm1_b = r.Take<S>(n(a + "norm1.bias", h + "norm1.bias"), Shape{d});
    if (hf) {
      b.qkv_w = Tensor<S>::Uninitialized(Shape{3 * d, d});
      b.qkv_b = Tensor<S>::Uninitialized(Shape{3 * d});
      const char* parts[3] = {"query", "key", "value"};
      for (int k = 0; k < 3; ++k) {
        const std::string q = h + "attention.attention." + parts[k];
        Tensor<S> w = r.Take<S>(q + ".weight", Shape{d, d}),
                  bias = r.Take<S>(q + ".bias", Shape{d});
        std::copy(w.data(), w.data() + d * d, b.qkv_w.data() + k * d * d);
        std::copy(bias.data(), bias.data() + d, b.qkv_b.data() + k * d);
      }
    } else {
      b.qkv_w = r.Take<S>(a + "attn.qkv.weight", Shape{3 * d, d});
      b.qkv_b = r.Take<S>(a + "attn.qkv.bias", Shape{3 * d});
    }
    b.proj_w =
        r.Take<S>(n(a + "attn.proj.weight", h + "attention.output.dense.weight"), Shape{d, d});
    b.proj_b = r.Take<S>(n(a + "attn.proj.bias", h + "attention.output.dense.bias"), Shape{d});
    b.ls1 = r.Take<S>(n(a + "ls1.gamma", h + "layer_scale1.lambda1"), Shape{d});
    b.norm2_w = r.Take<S>(n(a + "norm2.weight", h + "norm2.weight"), Shape{d});
    b.norm2_b = r.Take<S>(n(a + "norm2.bias", h + "norm2.bias"), Shape{d});
    b.fc1_w = r.Take<S>(n(a + "mlp.fc1.weight", h + "mlp.fc1.weight"), Shape{hid, d});
    b.fc1_b = r.Take<S>(n(a + "mlp.fc1.bias", h + "mlp.fc1.bias"), Shape{hid});
    b.fc2_w = r.Take<S>(n(a + "mlp.fc2.weight", h + "mlp.fc2.weight"), Shape{d, hid});
    b.fc2_b = r.Take<S>(n(a + "mlp.fc2.bias", h + "mlp.fc2.bias"), Shape{d});
    b.ls2 = r.Take<S>(n(a + "ls2.gamma", h + "layer_scale2.lambda1"), Shape{d});
    blocks_.push_back(std::move(b));
  }
  norm_w_ = r.Take<S>(n("norm.weight", "layernorm.weight"), Shape{d});
  norm_b_ = r.Take<S>(n("norm.bias", "layernorm.bias"), Shape{d});
  // The authors' ViT-L release carries no head; DINOv2 checkpoints with a classifier head
  // ("head.*") are not ViT feature files.
  r.Finish();
}

template <typename S>
void Dinov2Vit<S>::LoadRein(const TensorFile& file) {
  if (config_.registers > 0)
    throw std::invalid_argument(file.path() +
                                ": Rein is defined for DINOv2 models without registers");
  const int64_t d = config_.embed_dim, depth = config_.depth;
  if (!file.Has("learnable_tokens_a"))
    throw TensorFileError(file.path() + ": no Rein tensors (learnable_tokens_a) found");
  const TensorInfo& a_info = file.Info("learnable_tokens_a");
  if (a_info.shape.size() != 3)
    throw TensorFileError(file.path() + ": learnable_tokens_a has shape " + a_info.ShapeString() +
                          ", expected [layers, tokens, rank]");
  const int64_t t = a_info.shape[1], rank = a_info.shape[2];
  if (t < 2) throw TensorFileError(file.path() + ": Rein needs at least 2 tokens");
  StateDictReader r(file);
  Tensor<S> a = r.Take<S>("learnable_tokens_a", Shape{depth, t, rank});
  Tensor<S> b = r.Take<S>("learnable_tokens_b", Shape{depth, rank, d});
  Tensor<S> scale = r.Take<S>("scale", Shape{});
  Tensor<S> t2f_w = r.Take<S>("mlp_token2feat.weight", Shape{d, d});
  Tensor<S> t2f_b = r.Take<S>("mlp_token2feat.bias", Shape{d});
  Tensor<S> df_w = r.Take<S>("mlp_delta_f.weight", Shape{d, d});
  Tensor<S> df_b = r.Take<S>("mlp_delta_f.bias", Shape{d});
  // transform / merge build Mask2Former queries from the tokens; they change no feature.
  r.IgnorePrefix("transform.");
  r.IgnorePrefix("merge.");
  r.Finish();
  rein_.clear();
  for (int64_t l = 0; l < depth; ++l) {
    ReinLayer layer;
    layer.tokens = Tensor<S>::Uninitialized(Shape{t, d});
    Gemm(false, false, t, d, rank, a.data() + l * t * rank, rank, b.data() + l * rank * d, d, false,
         layer.tokens.data(), d);
    layer.values = Tensor<S>::Uninitialized(Shape{t - 1, d});
    Gemm(false, true, t - 1, d, d, layer.tokens.data() + d, d, t2f_w.data(), d, false,
         layer.values.data(), d);
    AddBias(layer.values.data(), 0, t - 1, d, t2f_b);
    rein_.push_back(std::move(layer));
  }
  delta_w_ = df_w;
  delta_b_ = df_b;
  rein_scale_ = scale[0];
}

template <typename S>
void Dinov2Vit<S>::RunBlock(const Block& b, S* t, int64_t n, S* scratch) const {
  const int64_t d = config_.embed_dim, hid = config_.mlp_hidden, heads = config_.heads,
                dh = d / heads;
  S* ya = scratch;              // n x d
  S* yb = ya + n * d;           // n x d
  S* qkv = yb + n * d;          // n x 3d
  S* hidden = qkv + 3 * n * d;  // n x hid
  LayerNormRows(t, n, d, b.norm1_w.data(), b.norm1_b.data(), kLayerNormEps, ya);
  Linear(ya, n, d, b.qkv_w, 3 * d, qkv,
         [&](int64_t r0, int64_t r1) { AddBias(qkv, r0, r1, 3 * d, b.qkv_b); });
  // Attention: one (head, block of queries) per work item.
  constexpr int64_t kQueryBlock = 256;
  const int64_t qblocks = (n + kQueryBlock - 1) / kQueryBlock;
  const S scale = S(1) / std::sqrt(S(dh));
  ParallelFor(heads * qblocks, [&](int64_t i0, int64_t i1) {
    AlignedBuffer<S> scores(kQueryBlock * n), sums(kQueryBlock);
    for (int64_t item = i0; item < i1; ++item) {
      const int64_t h = item / qblocks, q0 = (item % qblocks) * kQueryBlock,
                    qn = std::min(kQueryBlock, n - q0);
      const S* q = qkv + q0 * 3 * d + h * dh;
      const S* k = qkv + d + h * dh;
      const S* v = qkv + 2 * d + h * dh;
      Gemm(false, true, qn, n, dh, q, 3 * d, k, 3 * d, false, scores.data(), n);
      for (int64_t i = 0; i < qn; ++i) SoftmaxRow(scores.data() + i * n, n, scale, &sums[i]);
      S* out = ya + q0 * d + h * dh;
      Gemm(false, false, qn, dh, n, scores.data(), n, v, 3 * d, false, out, d);
      for (int64_t i = 0; i < qn; ++i) RowArray<S>(out + i * d, dh) /= sums[i];
    }
  });
  Linear(ya, n, d, b.proj_w, d, yb,
         [&](int64_t r0, int64_t r1) { AddScaledResidual(t, yb, r0, r1, d, b.proj_b, b.ls1); });
  LayerNormRows(t, n, d, b.norm2_w.data(), b.norm2_b.data(), kLayerNormEps, ya);
  Linear(ya, n, d, b.fc1_w, hid, hidden, [&](int64_t r0, int64_t r1) {
    ConstRowArray<S> ba(b.fc1_b.data(), hid);
    const S inv_sqrt2 = S(M_SQRT1_2);
    for (int64_t r = r0; r < r1; ++r) {
      RowArray<S> x(hidden + r * hid, hid);
      x += ba;
      x = S(0.5) * x * (S(1) + (x * inv_sqrt2).erf());
    }
  });
  Linear(hidden, n, hid, b.fc2_w, d, yb,
         [&](int64_t r0, int64_t r1) { AddScaledResidual(t, yb, r0, r1, d, b.fc2_b, b.ls2); });
}

template <typename S>
void Dinov2Vit<S>::RunRein(int l, S* f, int64_t n, S* scratch) const {
  const ReinLayer& rl = rein_[l];
  const int64_t d = config_.embed_dim, t = rl.tokens.dim(0);
  S* logits = scratch;    // n x t
  S* u = logits + n * t;  // n x d: d + f
  S* delta = u + n * d;   // n x d
  const S scale = S(1) / std::sqrt(S(d));
  ParallelFor(
      n,
      [&](int64_t r0, int64_t r1) {
        const int64_t m = r1 - r0;
        Gemm(false, true, m, t, d, f + r0 * d, d, rl.tokens.data(), d, false, logits + r0 * t, t);
        for (int64_t r = r0; r < r1; ++r) {
          S sum;
          SoftmaxRow(logits + r * t, t, scale, &sum);
          RowArray<S>(logits + r * t, t) /= sum;
        }
        // u = attn[:, 1:] values + f
        std::copy(f + r0 * d, f + r1 * d, u + r0 * d);
        Gemm(false, false, m, d, t - 1, logits + r0 * t + 1, t, rl.values.data(), d, true,
             u + r0 * d, d);
      },
      16);
  Linear(u, n, d, delta_w_, d, delta, [&](int64_t r0, int64_t r1) {
    ConstRowArray<S> ba(delta_b_.data(), d);
    for (int64_t r = r0; r < r1; ++r)
      RowArray<S>(f + r * d, d) += rein_scale_ * (ConstRowArray<S>(delta + r * d, d) + ba);
  });
}

template <typename S>
Tensor<S> Dinov2Vit<S>::Forward(const Tensor<S>& x, const VitTap& tap) const {
  const int64_t p = config_.patch, d = config_.embed_dim, reg = config_.registers;
  if (x.rank() != 4 || x.dim(1) != 3 || x.dim(2) % p != 0 || x.dim(3) % p != 0 || x.dim(2) == 0 ||
      x.dim(3) == 0)
    ThrowShapeError("Dinov2Vit",
                    "input must be B x 3 x H x W with H, W multiples of " + std::to_string(p) +
                        " (pad it: encoders/dinov2_encoder.h)",
                    x.shape());
  const int last = tap.block < 0 ? config_.depth - 1 : tap.block;
  if (last >= config_.depth)
    throw std::invalid_argument("Dinov2Vit: tap block " + std::to_string(tap.block) + " of a " +
                                std::to_string(config_.depth) + "-block model");
  const int64_t batch = x.dim(0), hh = x.dim(2), ww = x.dim(3), h = hh / p, w = ww / p, np = h * w,
                n = 1 + reg + np;
  // Position embedding of the patches for this grid.
  const Tensor<S> grid_pos = [&] {
    Tensor<S> g = Tensor<S>::Uninitialized(Shape{int64_t{grid_} * grid_, d});
    std::copy(pos_.data() + d, pos_.data() + pos_.numel(), g.data());
    if (np == int64_t{grid_} * grid_ && hh == ww) return g;
    return ResamplePosEmbed(g, grid_, static_cast<int>(h), static_cast<int>(w),
                            config_.interpolate_offset, config_.interpolate_antialias);
  }();
  const int64_t t_rein = rein_.empty() ? 0 : rein_[0].tokens.dim(0);
  const int64_t kp = 3 * p * p;
  const int64_t scratch_size =
      std::max({n * (5 * d + config_.mlp_hidden), n * (t_rein + 2 * d), np * kp});
  // Aligned, as every buffer the row kernels and the GEMMs see (graph/aligned_buffer.h).
  AlignedBuffer<S> scratch(scratch_size), tokens(n * d);
  Tensor<S> out = Tensor<S>::Uninitialized(Shape{batch, d, h, w});
  for (int64_t bi = 0; bi < batch; ++bi) {
    // Patch embedding: the n patches as rows of a (np x 3 p p) matrix, then one GEMM.
    S* patches = scratch.data();
    const S* img = x.data() + bi * 3 * hh * ww;
    ParallelFor(np, [&](int64_t t0, int64_t t1) {
      for (int64_t t = t0; t < t1; ++t) {
        const int64_t py = t / w, px = t % w;
        S* row = patches + t * kp;
        for (int64_t c = 0; c < 3; ++c)
          for (int64_t ky = 0; ky < p; ++ky) {
            const S* src = img + (c * hh + py * p + ky) * ww + px * p;
            std::copy(src, src + p, row + (c * p + ky) * p);
          }
      }
    });
    S* t = tokens.data();
    S* tp = t + (1 + reg) * d;
    Linear(patches, np, kp, patch_w_, d, tp, [&](int64_t r0, int64_t r1) {
      ConstRowArray<S> ba(patch_b_.data(), d);
      for (int64_t r = r0; r < r1; ++r)
        RowArray<S>(tp + r * d, d) += ba + ConstRowArray<S>(grid_pos.data() + r * d, d);
    });
    RowArray<S>(t, d) = ConstRowArray<S>(cls_.data(), d) + ConstRowArray<S>(pos_.data(), d);
    if (reg > 0) std::copy(registers_.data(), registers_.data() + reg * d, t + d);
    for (int l = 0; l <= last; ++l) {
      RunBlock(blocks_[l], t, n, scratch.data());
      if (!rein_.empty()) RunRein(l, t + d, n - 1, scratch.data());
    }
    S* src = tp;
    if (tap.norm) {
      LayerNormRows(tp, np, d, norm_w_.data(), norm_b_.data(), kLayerNormEps, scratch.data());
      src = scratch.data();
    }
    // Tokens (np x d) -> d x h x w.
    S* o = out.data() + bi * d * np;
    ParallelFor(d, [&](int64_t c0, int64_t c1) {
      for (int64_t c = c0; c < c1; ++c)
        for (int64_t k = 0; k < np; ++k) o[c * np + k] = src[k * d + c];
    });
  }
  return out;
}

template class Dinov2Vit<float>;
template class Dinov2Vit<double>;

}  // namespace flowclas::encoders
