#include "encoders/onnx_encoder.h"

#include <algorithm>
#include <stdexcept>

namespace flowclas::encoders {

Tensor<float> TokensToGrid(const cv::Mat& blob, int prefix, int h, int w, const std::string& who) {
  if (blob.dims != 3)
    throw std::runtime_error(who + ": token output must be N x T x C, got " +
                             std::to_string(blob.dims) + " dims");
  const int n = blob.size[0], t = blob.size[1], c = blob.size[2];
  if (t - prefix != h * w)
    throw std::runtime_error(who + ": " + std::to_string(t) + " tokens minus " +
                             std::to_string(prefix) + " prefix tokens do not form a " +
                             std::to_string(h) + "x" + std::to_string(w) + " grid");
  Tensor<float> out(Shape{n, c, h, w});
  const float* src = blob.ptr<float>();
  for (int b = 0; b < n; ++b)
    for (int k = 0; k < h * w; ++k) {
      const float* tok = src + (int64_t(b) * t + prefix + k) * c;
      for (int ch = 0; ch < c; ++ch) out.at(b, ch, k / w, k % w) = tok[ch];
    }
  return out;
}

OnnxEncoder::OnnxEncoder(const EncoderDescription& description, const OnnxEncoderOptions& options)
    : desc_(description) {
  tap_name_ = options.tap.empty() ? desc_.default_tap : options.tap;
  auto it = desc_.taps.find(tap_name_);
  if (it == desc_.taps.end()) {
    std::string known;
    for (const auto& [k, v] : desc_.taps) known += (known.empty() ? "" : ", ") + k;
    throw std::runtime_error(desc_.name + ": unknown tap \"" + tap_name_ +
                             "\" (described: " + known + ")");
  }
  tap_ = it->second;
  model_path_ = ResolveModelPath(desc_, options.model_dir);
  try {
    net_ = cv::dnn::readNetFromONNX(model_path_);
  } catch (const cv::Exception& e) {
    throw std::runtime_error(model_path_ + ": OpenCV cannot import the ONNX model: " + e.what());
  }
  if (net_.empty()) throw std::runtime_error(model_path_ + ": OpenCV imported an empty network");
  net_.setPreferableBackend(cv::dnn::DNN_BACKEND_OPENCV);
  net_.setPreferableTarget(cv::dnn::DNN_TARGET_CPU);
  // The tap must be a layer of the graph (graph outputs are named after their producing layer).
  const std::vector<std::string> outs = net_.getUnconnectedOutLayersNames();
  const std::vector<std::string> layers = net_.getLayerNames();
  if (std::find(outs.begin(), outs.end(), tap_name_) == outs.end() &&
      std::find(layers.begin(), layers.end(), tap_name_) == layers.end()) {
    std::string known;
    for (const auto& o : outs) known += (known.empty() ? "" : ", ") + o;
    throw std::runtime_error(model_path_ + ": the network has no output \"" + tap_name_ +
                             "\" (its outputs: " + known + ")");
  }
}

std::vector<float> OnnxEncoder::input_scale() const {
  std::vector<float> a(3);
  for (int c = 0; c < 3; ++c) a[c] = static_cast<float>(desc_.scale / desc_.std[c]);
  return a;
}

std::vector<float> OnnxEncoder::input_offset() const {
  std::vector<float> o(3);
  for (int c = 0; c < 3; ++c) o[c] = static_cast<float>(-desc_.mean[c] / desc_.std[c]);
  return o;
}

cv::Mat OnnxEncoder::MakeBlob(const std::vector<cv::Mat>& images) const {
  CheckBatch(images, name());
  const std::vector<float> scale = input_scale(), offset = input_offset();
  const Padding pad = PaddingToMultiple(images[0].size(), desc_.input_multiple);
  const cv::Size ps = PaddedSize(images[0].size(), desc_.input_multiple);
  const int sizes[4] = {static_cast<int>(images.size()), 3, ps.height, ps.width};
  cv::Mat blob(4, sizes, CV_32F);
  const int64_t plane = int64_t(ps.height) * ps.width;
  for (size_t b = 0; b < images.size(); ++b) {
    const cv::Mat padded = PadImage(images[b], pad);
    float* dst = blob.ptr<float>() + int64_t(b) * 3 * plane;
    for (int c = 0; c < 3; ++c) {
      const int src_c = desc_.bgr ? 2 - c : c;  // images are RGB
      const float a = scale[c], o = offset[c];
      for (int r = 0; r < ps.height; ++r) {
        const cv::Vec3b* row = padded.ptr<cv::Vec3b>(r);
        float* out = dst + int64_t(c) * plane + int64_t(r) * ps.width;
        for (int x = 0; x < ps.width; ++x) out[x] = row[x][src_c] * a + o;
      }
    }
  }
  return blob;
}

Tensor<float> OnnxEncoder::Encode(const std::vector<cv::Mat>& images) const {
  const cv::Mat blob = MakeBlob(images);
  const int n = blob.size[0];
  const int h = blob.size[2] / tap_.stride, w = blob.size[3] / tap_.stride;
  std::vector<cv::Mat> outs;
  // Held until the output is copied out: Net::forward hands back headers of the network's own
  // output blobs, which the next forward (another thread's Encode) overwrites in place.
  std::lock_guard<std::mutex> lock(mutex_);
  try {
    net_.setInput(blob);
    net_.forward(outs, std::vector<cv::String>{tap_name_});
  } catch (const cv::Exception& e) {
    throw std::runtime_error(model_path_ + ": forward to \"" + tap_name_ +
                             "\" failed: " + e.what());
  }
  if (outs.size() != 1) throw std::runtime_error(model_path_ + ": expected one tap output");
  const cv::Mat& out = outs[0];
  if (out.type() != CV_32F) throw std::runtime_error(model_path_ + ": tap output is not float");
  auto shape_str = [&]() {
    std::string s;
    for (int i = 0; i < out.dims; ++i) s += (i ? "x" : "") + std::to_string(out.size[i]);
    return s;
  };
  if (tap_.tokens) {
    if (out.dims != 3 || out.size[0] != n || out.size[2] != tap_.channels)
      throw std::runtime_error(model_path_ + ": tap " + tap_name_ + " is " + shape_str() +
                               ", expected " + std::to_string(n) + " x T x " +
                               std::to_string(tap_.channels));
    return TokensToGrid(out, tap_.prefix_tokens, h, w, model_path_ + " tap " + tap_name_);
  }
  if (out.dims != 4 || out.size[0] != n || out.size[1] != tap_.channels || out.size[2] != h ||
      out.size[3] != w)
    throw std::runtime_error(model_path_ + ": tap " + tap_name_ + " is " + shape_str() +
                             ", expected " + std::to_string(n) + "x" +
                             std::to_string(tap_.channels) + "x" + std::to_string(h) + "x" +
                             std::to_string(w) + " for a " + std::to_string(blob.size[3]) + "x" +
                             std::to_string(blob.size[2]) + " input");
  Tensor<float> t(Shape{n, tap_.channels, h, w});
  const cv::Mat cont = out.isContinuous() ? out : out.clone();
  std::copy(cont.ptr<float>(), cont.ptr<float>() + t.numel(), t.data());
  return t;
}

}  // namespace flowclas::encoders
