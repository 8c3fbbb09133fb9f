#include "encoders/dinov2_encoder.h"

#include <stdexcept>

namespace flowclas::encoders {

namespace {

constexpr float kMean[3] = {0.485f, 0.456f, 0.406f};
constexpr float kStd[3] = {0.229f, 0.224f, 0.225f};

// A Rein file: an mmsegmentation checkpoint (state_dict, backbone.reins.*) or a bare state dict
// with or without the "reins." / "backbone.reins." prefix. mmengine checkpoints also pickle
// objects of their own beside the state dict (message_hub's HistoryBuffer, numpy arrays): those
// become inert placeholders (opaque_globals, never called); the tensors still need torch's
// accepted globals.
TensorFile OpenRein(const std::string& path) {
  const TensorFile plain = TensorFile::Open(path, {"", "", true});
  if (plain.Has("state_dict.backbone.reins.learnable_tokens_a"))
    return TensorFile::Open(path, {"state_dict", "backbone.reins.", true});
  for (const char* prefix : {"backbone.reins.", "reins.", ""})
    if (plain.Has(std::string(prefix) + "learnable_tokens_a"))
      return TensorFile::Open(path, {"", prefix, true});
  throw TensorFileError(path +
                        ": no Rein tensors (learnable_tokens_a, under state_dict."
                        "backbone.reins., backbone.reins., reins. or at the top level)");
}

}  // namespace

VitConfig InferVitConfig(const TensorFile& weights, int heads, const std::string& interpolate) {
  const bool hf = weights.Has("embeddings.cls_token");
  const std::string cls = hf ? "embeddings.cls_token" : "cls_token";
  const std::string fc1 = hf ? "encoder.layer.0.mlp.fc1.weight" : "blocks.0.mlp.fc1.weight";
  const std::string reg = hf ? "embeddings.register_tokens" : "register_tokens";
  if (!weights.Has(cls) || !weights.Has(fc1))
    throw TensorFileError(weights.path() + ": not a DINOv2 state dict (no " + cls + " / " + fc1 +
                          ")");
  VitConfig c;
  c.embed_dim = static_cast<int>(weights.Info(cls).shape.back());
  c.mlp_hidden = static_cast<int>(weights.Info(fc1).shape[0]);
  c.depth = 0;
  while (
      weights.Has((hf ? "encoder.layer." : "blocks.") + std::to_string(c.depth) + ".norm1.weight"))
    ++c.depth;
  c.registers = weights.Has(reg) ? static_cast<int>(weights.Info(reg).shape[1]) : 0;
  if (heads <= 0) throw std::invalid_argument("dinov2:custom needs heads=<n>");
  c.heads = heads;
  const std::string mode = interpolate.empty() ? (c.registers ? "size" : "offset") : interpolate;
  if (mode == "offset") {
    c.interpolate_offset = 0.1;
    c.interpolate_antialias = false;
  } else if (mode == "size") {
    c.interpolate_offset = 0.0;
    c.interpolate_antialias = true;
  } else {
    throw std::invalid_argument("interpolate must be offset or size, got \"" + interpolate + "\"");
  }
  return c;
}

Dinov2Encoder::Dinov2Encoder(const Dinov2EncoderOptions& o) {
  if (o.weights.empty()) throw std::invalid_argument("dinov2 encoder: no weight file given");
  const TensorFile weights = TensorFile::Open(o.weights);
  VitConfig config;
  if (o.model == "custom") {
    config = InferVitConfig(weights, o.heads, o.interpolate);
  } else {
    config = VitConfig::Preset(o.model);
    if (o.heads > 0 || !o.interpolate.empty())
      throw std::invalid_argument("dinov2:" + o.model + ": heads= and interpolate= are for custom");
    const VitConfig found = InferVitConfig(weights, config.heads, "");
    if (found.embed_dim != config.embed_dim || found.depth != config.depth ||
        found.registers != config.registers)
      throw std::invalid_argument(o.weights + ": holds a " + found.ToString() + ", not " + o.model +
                                  " (" + config.ToString() + ")");
  }
  vit_ = std::make_unique<Dinov2Vit<float>>(config, weights);
  if (!o.rein.empty()) vit_->LoadRein(OpenRein(o.rein));
  tap_ = o.tap.empty() ? (o.rein.empty() ? VitTap::LastBlockNorm() : VitTap::LastBlock())
                       : VitTap::Parse(o.tap);
  if (tap_.block >= config.depth)
    throw std::invalid_argument("dinov2: tap block " + std::to_string(tap_.block) + " of a " +
                                std::to_string(config.depth) + "-block model");
  name_ = "dinov2:" + o.model + (o.rein.empty() ? "" : "+rein") + ":" +
          (o.tap.empty() ? (o.rein.empty() ? "last_block_norm" : "last_block") : o.tap);
}

Tensor<float> Dinov2Encoder::Preprocess(const std::vector<cv::Mat>& images) const {
  CheckBatch(images, name());
  const int m = input_multiple();
  const Padding pad = PaddingToMultiple(images[0].size(), m);
  const cv::Size ps = PaddedSize(images[0].size(), m);
  Tensor<float> x = Tensor<float>::Uninitialized(
      Shape{static_cast<int64_t>(images.size()), 3, ps.height, ps.width});
  const int64_t plane = int64_t{ps.height} * ps.width;
  for (size_t b = 0; b < images.size(); ++b) {
    const cv::Mat padded = PadImage(images[b], pad);
    for (int c = 0; c < 3; ++c) {
      const float a = 1.f / (255.f * kStd[c]), off = -kMean[c] / kStd[c];
      float* dst = x.data() + (int64_t(b) * 3 + c) * plane;
      for (int r = 0; r < ps.height; ++r) {
        const cv::Vec3b* row = padded.ptr<cv::Vec3b>(r);
        for (int col = 0; col < ps.width; ++col)
          dst[int64_t{r} * ps.width + col] = row[col][c] * a + off;
      }
    }
  }
  return x;
}

Tensor<float> Dinov2Encoder::Encode(const std::vector<cv::Mat>& images) const {
  return vit_->Forward(Preprocess(images), tap_);
}

}  // namespace flowclas::encoders
