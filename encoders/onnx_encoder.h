#ifndef FLOWCLAS_ENCODERS_ONNX_ENCODER_H_
#define FLOWCLAS_ENCODERS_ONNX_ENCODER_H_

// OnnxEncoder: a frozen pretrained backbone run with OpenCV DNN (cv::dnn::readNetFromONNX,
// OpenCV 4.6): the CPU-sized CNN backbones (ESPNet, MobileNet) and any model exported to ONNX with
// a description (encoder_description.h).
//
//   OnnxEncoderOptions opt;
//   opt.tap = "feat_s8";     // "" = the description's default tap
//   const std::string dir = EncoderDescriptionDir();      // encoder_description.h
//   OnnxEncoder enc(LoadEncoderDescription(dir + "/espnetv2_s2.0_cityscapes.json"), opt);
//   Tensor<float> f = enc.Encode({rgb});     // 1 x 256 x 32 x 64 for a 512 x 256 input
//
// Each image is padded to the description's input_multiple (encoder.h), converted to float
// planes in the model's channel order and normalised as (x * scale - mean) / std, batched into
// one NCHW blob and run up to the named tap output (net.forward(outs, {tap})). The tap's output
// must have the described channel count and H'/W' = padded size / stride; a ViT token output
// (N x T x C) is reshaped to the grid after dropping its prefix tokens. A missing model file, an
// unknown tap, a failed import or a shape that does not match is a std::runtime_error naming the
// model. cv::dnn::Net is not thread-safe, so Encode() serialises calls with a mutex (OpenCV
// parallelises each forward pass internally).

#include <memory>
#include <mutex>
#include <opencv2/dnn.hpp>
#include <string>

#include "encoders/encoder.h"
#include "encoders/encoder_description.h"

namespace flowclas::encoders {

struct OnnxEncoderOptions {
  std::string tap;        // "" = description's default_tap
  std::string model_dir;  // where to look first for the model file ("" = the usual places)
};

// Drops `prefix` tokens of an N x T x C blob and reshapes the rest to N x C x h x w; throws
// naming `who` when T - prefix != h * w.
Tensor<float> TokensToGrid(const cv::Mat& blob, int prefix, int h, int w, const std::string& who);

class OnnxEncoder : public Encoder {
 public:
  OnnxEncoder(const EncoderDescription& description, const OnnxEncoderOptions& options = {});
  Tensor<float> Encode(const std::vector<cv::Mat>& images) const override;
  int channels() const override { return tap_.channels; }
  int stride() const override { return tap_.stride; }
  int input_multiple() const override { return desc_.input_multiple; }
  std::string name() const override { return desc_.name + ":" + tap_name_; }
  const std::string& model_path() const { return model_path_; }
  const EncoderDescription& description() const { return desc_; }
  const std::string& tap_name() const { return tap_name_; }
  // The network's input normalisation per input channel c (the model's channel order):
  // blob = pixel * input_scale()[c] + input_offset()[c], i.e. (pixel * scale - mean) / std.
  std::vector<float> input_scale() const;
  std::vector<float> input_offset() const;

  // The normalised NCHW float blob the network sees (after padding); exposed for tests.
  cv::Mat MakeBlob(const std::vector<cv::Mat>& images) const;

 private:
  EncoderDescription desc_;
  std::string tap_name_;
  EncoderTap tap_;
  std::string model_path_;
  mutable cv::dnn::Net net_;
  mutable std::mutex mutex_;
};

}  // namespace flowclas::encoders

#endif  // FLOWCLAS_ENCODERS_ONNX_ENCODER_H_
